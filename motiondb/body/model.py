"""The MMM reference model: its definition (config/model/mmm.yaml), marker sets and subject scaling.

The model is plain data (frozen dataclasses). The normalised reference model has body height
1 m and mass 1 kg; :func:`scale` returns the same structure in metres and kilograms for a
subject. Kinematics (forward kinematics, Jacobians, centre of mass) live in
:mod:`motiondb.body.kinematics`, which builds a pinocchio model from a :class:`BodyModel`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import numpy as np
import yaml

from motiondb.errors import ModelError
from motiondb.resources import MARKERSET_DIR, MODEL_DIR

DEFAULT_MODEL = MODEL_DIR / "mmm.yaml"
GRAVITY = 9.80665
"""Standard gravity (m/s², along −z) of every model: the pinocchio model of
:func:`motiondb.body.kinematics.build` (whose inverse dynamics apply it) and the OpenSim export."""
ROOT_JOINTS = ("root_x", "root_y", "root_z", "root_yaw", "root_pitch", "root_roll")
"""Root coordinates in configuration order: position (m), then yaw, pitch, roll (rad) such that
R = Rz(yaw)·Ry(pitch)·Rx(roll) (MMM's RootRotation stores (roll, pitch, yaw))."""
ROOT_RPY = tuple(ROOT_JOINTS.index(f"root_{a}") for a in ("roll", "pitch", "yaw"))
"""Columns of a configuration holding (roll, pitch, yaw), the order of MMM's RootRotation (and
of every ``*_rpy_rad`` array): ``rpy = q[:, ROOT_RPY]`` and ``q[:, ROOT_RPY] = rpy``."""

_AXES = {"x": 0, "y": 1, "z": 2}
_ROTATION_TOLERANCE = 1e-5


@dataclass(frozen=True)
class Joint:
    """One rotational DoF: axis in the frame left by the previous joint; limits in radians."""

    name: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    added: bool = False


@dataclass(frozen=True)
class Segment:
    """A rigid segment moved by its joints.

    Lengths and positions are fractions of body height in the reference model and metres in a
    scaled one; ``mass`` is a fraction of body mass (reference) or kilograms (scaled).
    ``marker_scale`` converts marker offsets (fractions of height) to this segment's metres.
    """

    name: str
    parent: str | None
    origin: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...]
    joints: tuple[Joint, ...]
    length: float
    long_axis: str
    mass: float
    com: tuple[float, float, float]
    gyration: tuple[float, float, float]
    description: str
    gyration_length: float
    marker_scale: float = 1.0

    def principal_inertia(self) -> tuple[float, float, float]:
        """Moments of inertia about the CoM along the segment frame's x, y, z axes.

        I = m (r·L)² from the radii of gyration, L = ``gyration_length`` (the length of the
        anthropometric segment the radii refer to): the longitudinal radius goes to the long
        axis, the sagittal and transverse radii to the other two axes in x, y, z order.
        """
        long_index = _AXES[self.long_axis]
        others = [i for i in range(3) if i != long_index]
        moments = [0.0, 0.0, 0.0]
        radii = {others[0]: self.gyration[0], others[1]: self.gyration[1]}
        radii[long_index] = self.gyration[2]
        for axis, radius in radii.items():
            moments[axis] = self.mass * (radius * self.gyration_length) ** 2
        return (moments[0], moments[1], moments[2])


@dataclass(frozen=True)
class Marker:
    """A virtual marker: segment and offset in the segment frame (fraction of body height), and
    its relative weight in the IK (1 for a marker on a bony landmark; lower for one whose
    placement varies between subjects, such as a thigh or shank wand marker)."""

    name: str
    segment: str
    offset: tuple[float, float, float]
    weight: float = 1.0


@dataclass(frozen=True)
class MarkerSet:
    """A named set of virtual markers attached to model segments."""

    name: str
    description: str
    markers: tuple[Marker, ...]

    @property
    def labels(self) -> tuple[str, ...]:
        """Marker labels in file order."""
        return tuple(m.name for m in self.markers)


@dataclass(frozen=True)
class BodyModel:
    """The MMM body model: segments in parent-before-child order, joint sets, body size."""

    name: str
    segments: tuple[Segment, ...]
    joint_sets: Mapping[str, tuple[str, ...]]
    floor_to_root: float
    height: float = 1.0
    mass: float = 1.0

    @property
    def joints(self) -> tuple[Joint, ...]:
        """All rotational joints (root excluded) in configuration order."""
        return tuple(j for s in self.segments for j in s.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of all rotational joints in configuration order."""
        return tuple(j.name for j in self.joints)

    @property
    def dof(self) -> int:
        """Degrees of freedom including the 6-DoF root."""
        return len(ROOT_JOINTS) + len(self.joints)

    def segment(self, name: str) -> Segment:
        """The segment called ``name``."""
        for s in self.segments:
            if s.name == name:
                return s
        raise KeyError(name)

    def marker_offset(self, marker: Marker) -> np.ndarray:
        """A marker's position (m) in its segment's frame: its offset (a fraction of body
        height) times the segment's ``marker_scale``."""
        return np.asarray(marker.offset, dtype=float) * self.segment(marker.segment).marker_scale

    def joint_set(self, name: str) -> tuple[str, ...]:
        """Joint names of the named active joint set."""
        try:
            return self.joint_sets[name]
        except KeyError:
            known = ", ".join(sorted(self.joint_sets))
            raise ModelError(f"unknown joint set {name!r}; known: {known}") from None


def _vector(value: object, where: str, size: int = 3) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != size:
        raise ModelError(f"{where}: expected a list of {size} numbers, found {value!r}")
    try:
        return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: expected numbers, found {value!r}") from None


def nearest_rotation(matrix: np.ndarray, where: str) -> np.ndarray:
    """Project a nearly orthonormal 3×3 matrix (rounded figures) onto SO(3)."""
    u, _, vt = np.linalg.svd(matrix)
    rotation = u @ vt
    if np.linalg.det(rotation) < 0 or np.abs(rotation - matrix).max() > _ROTATION_TOLERANCE:
        raise ModelError(f"{where}: rotation is not a proper rotation matrix: {matrix.tolist()}")
    return rotation


def _parse_joint(raw: Mapping, where: str) -> Joint:
    axis = np.array(_vector(raw.get("axis"), f"{where}.axis"))
    if not math.isclose(float(np.linalg.norm(axis)), 1.0, abs_tol=1e-9):
        raise ModelError(f"{where}.axis: expected a unit vector, found {axis.tolist()}")
    lower, upper = (math.radians(v) for v in _vector(raw.get("limits_deg"), f"{where}.limits", 2))
    if lower > upper:
        raise ModelError(f"{where}.limits_deg: lower limit above upper limit")
    return Joint(
        str(raw["name"]), tuple(axis.tolist()), lower, upper, bool(raw.get("added", False))
    )


def _parse_segment(raw: Mapping, where: str) -> Segment:
    name = str(raw.get("name", ""))
    where = f"{where}[{name}]"
    rotation = np.eye(3)
    if "rotation" in raw:
        rows = raw["rotation"]
        matrix = np.array([_vector(r, f"{where}.rotation") for r in rows])
        rotation = nearest_rotation(matrix, f"{where}.rotation")
    long_axis = str(raw.get("long_axis", "z"))
    if long_axis not in _AXES:
        raise ModelError(f"{where}.long_axis: expected x, y or z, found {long_axis!r}")
    mass = float(raw.get("mass", 0.0))
    joints = tuple(
        _parse_joint(j, f"{where}.joints[{i}]") for i, j in enumerate(raw.get("joints", []))
    )
    return Segment(
        name=name,
        parent=raw.get("parent"),
        origin=_vector(raw.get("origin", [0, 0, 0]), f"{where}.origin"),
        rotation=tuple(tuple(r) for r in rotation.tolist()),
        joints=joints,
        length=float(raw["length"]),
        long_axis=long_axis,
        mass=mass,
        com=_vector(raw.get("com", [0, 0, 0]), f"{where}.com"),
        gyration=_vector(raw.get("gyration", [0, 0, 0]), f"{where}.gyration"),
        description=str(raw.get("description", "")),
        gyration_length=float(raw.get("gyration_length", raw["length"])),
    )


def _select_joints(names: tuple[str, ...], rule: Mapping, where: str) -> tuple[str, ...]:
    include = tuple(rule.get("include", ()))
    exclude = tuple(rule.get("exclude", ()))
    if not include:
        raise ModelError(f"{where}: a joint set needs `include` prefixes")
    selected = tuple(
        n
        for n in names
        if ("*" in include or n.startswith(include)) and not (exclude and n.startswith(exclude))
    )
    if not selected:
        raise ModelError(f"{where}: selects no joint")
    return selected


def _check(model: BodyModel, path: Path) -> None:
    seen: set[str] = set()
    joint_names: set[str] = set(ROOT_JOINTS)
    branch: list[str] = []  # segments from the root to the previous one (depth-first order)
    for s in model.segments:
        if s.name in seen:
            raise ModelError(f"{path}: segment {s.name!r} defined twice")
        if (s.parent is None) != (not seen):
            raise ModelError(f"{path}: segment {s.name!r}: only the first segment has no parent")
        if s.parent is not None and s.parent not in branch:
            raise ModelError(
                f"{path}: segment {s.name!r}: parent {s.parent!r} must come before it, with "
                "segments listed depth-first (the order of the configuration vector)"
            )
        while branch and branch[-1] != s.parent:
            branch.pop()
        branch.append(s.name)
        if s.mass < 0 or s.length <= 0:
            raise ModelError(f"{path}: segment {s.name!r}: mass must be >= 0 and length > 0")
        for j in s.joints:
            if j.name in joint_names:
                raise ModelError(f"{path}: joint {j.name!r} defined twice")
            joint_names.add(j.name)
        seen.add(s.name)
    total = sum(s.mass for s in model.segments)
    if not math.isclose(total, 1.0, abs_tol=1e-9):
        raise ModelError(f"{path}: segment mass fractions sum to {total}, expected 1")


@cache
def load_model(path: Path = DEFAULT_MODEL) -> BodyModel:
    """Load and validate the normalised reference model (height 1 m, mass 1 kg)."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ModelError(f"{path}: cannot read model definition: {exc}") from exc
    segments = tuple(
        _parse_segment(s, f"{path}: segments[{i}]") for i, s in enumerate(raw["segments"])
    )
    names = tuple(j.name for s in segments for j in s.joints)
    joint_sets = {
        key: _select_joints(names, rule, f"{path}: joint_sets.{key}")
        for key, rule in raw.get("joint_sets", {}).items()
    }
    model = BodyModel(
        name=str(raw.get("name", path.stem)),
        segments=segments,
        joint_sets=joint_sets,
        floor_to_root=float(raw["floor_to_root"]),
    )
    _check(model, path)
    return model


def _parse_marker_set(path: Path, model: BodyModel) -> MarkerSet:
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ModelError(f"{path}: cannot read marker set: {exc}") from exc
    segments = {s.name for s in model.segments}
    markers = []
    for label, spec in raw.get("markers", {}).items():
        if spec.get("segment") not in segments:
            raise ModelError(f"{path}: marker {label}: unknown segment {spec.get('segment')!r}")
        weight = spec.get("weight", 1.0)
        if not (isinstance(weight, (int, float)) and 0 < weight <= 10):
            raise ModelError(f"{path}: marker {label}: expected a weight in (0, 10], found "
                             f"{weight!r}")
        markers.append(Marker(str(label), spec["segment"],
                              _vector(spec.get("offset"), f"{path}: {label}"), float(weight)))
    if not markers:
        raise ModelError(f"{path}: marker set has no markers")
    return MarkerSet(
        str(raw.get("name", path.stem)), str(raw.get("description", "")), tuple(markers)
    )


@cache
def load_marker_set_labels(directory: Path = MARKERSET_DIR) -> dict[str, tuple[str, ...]]:
    """The labels of every marker set of the project, by name, read without the model (what
    ingestion matches capture labels against)."""
    labels = {}
    for path in sorted(Path(directory).glob("*.yaml")):
        try:
            raw = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ModelError(f"{path}: cannot read marker set: {exc}") from exc
        labels[str(raw.get("name", path.stem))] = tuple(str(k) for k in raw.get("markers", {}))
    return labels


@cache
def load_marker_sets(directory: Path = MARKERSET_DIR) -> dict[str, MarkerSet]:
    """All marker sets of the project (config/model/markersets/*.yaml), by name."""
    model = load_model()
    sets = [_parse_marker_set(p, model) for p in sorted(Path(directory).glob("*.yaml"))]
    return {s.name: s for s in sets}


def scale(
    model: BodyModel,
    height: float,
    mass: float,
    segment_lengths: Mapping[str, float] | None = None,
) -> BodyModel:
    """Scale the normalised model to a subject of ``height`` (m) and ``mass`` (kg).

    Lengths scale uniformly with height, masses with body mass; inertia follows from the radii of
    gyration. ``segment_lengths`` (m) overrides single segments: the segment's child joint
    origins, centre of mass and markers are stretched by ``length / (fraction · height)``.
    """
    if not (0.3 <= height <= 3.0) or not (1.0 <= mass <= 500.0):
        raise ModelError(f"implausible subject size: height {height} m, mass {mass} kg")
    lengths = dict(segment_lengths or {})
    unknown = set(lengths) - {s.name for s in model.segments}
    if unknown:
        raise ModelError(f"segment_lengths: unknown segments {sorted(unknown)}")
    factors = {
        s.name: (lengths[s.name] / (s.length * height) if s.name in lengths else 1.0)
        for s in model.segments
    }
    if any(f <= 0 for f in factors.values()):
        raise ModelError("segment_lengths: lengths must be positive")
    scaled = []
    for s in model.segments:
        own = factors[s.name] * height
        parent = factors[s.parent] * height if s.parent else height
        scaled.append(
            replace(
                s,
                origin=tuple(v * parent for v in s.origin),
                length=s.length * own,
                gyration_length=s.gyration_length * own,
                mass=s.mass * mass,
                com=tuple(v * own for v in s.com),
                marker_scale=own,
            )
        )
    return replace(model, segments=tuple(scaled), height=height, mass=mass)
