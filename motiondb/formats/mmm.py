"""MMM XML motions, read and written: MMM 2.0 (``<MMM version="2.0">``) and legacy KIT-ML.

MMM XML keeps MMMTools' units: positions in millimetres, angles in radians, root rotation as
roll-pitch-yaw with R = Rz(yaw)·Ry(pitch)·Rx(roll), stored in that order (roll, pitch, yaw).
:class:`MMMMotion` holds SI units: positions in metres. Joint names lose MMM's ``_joint``
suffix (``BPx_joint`` → ``BPx``) and get it back when written.

Formats (the structure of the real files MMMTools writes):

* MMM 2.0 — ``<MMM version="2.0">`` with one ``<Motion name type synchronized>`` per subject or
  object, holding ``<Model path>`` (with ``<ModelProcessorConfig type="Winter">`` for a
  subject: ``Height`` m, ``Mass`` kg, further entries such as ``HandLength`` as stored) and
  ``<Sensors>``: ``ModelPose`` (``RootPosition`` mm, ``RootRotation`` rad), one or more
  ``Kinematic`` (``<Configuration>`` of ``<Joint name>``, ``JointPosition`` rad) and
  ``MoCapMarker`` (``<MarkerPosition name>`` mm; a marker missing in a frame has no element).
  Every ``<Measurement timestep>`` carries its time in seconds. MotionDB adds its own sensor
  types in the same pattern (:class:`SensorStream`, ``<Sensor type name>``): ``ForcePlate``
  (``Force`` N, ``Torque`` N·m, ``CoP`` mm), ``Force`` (a hand-held force sensor: ``Force`` N)
  and ``IMU`` (``Acceleration`` m/s², ``AngularVelocity`` rad/s), three values per element; a
  value missing in a frame (NaN) has no element. Readers that do not know them skip them.
* legacy — ``<MMM>`` with ``<Motion name>`` holding ``<Model><File>``, ``ModelProcessorConfig``,
  ``JointOrder`` and ``MotionFrames``: per ``MotionFrame`` a ``Timestep`` (s), optional
  ``AngularMomentum`` and ``CoM``, ``RootPosition`` (mm), ``RootRotation``, ``JointPosition``,
  ``JointVelocity`` (rad/s) and ``JointAcceleration`` (rad/s²). There are no markers.

Lossless round trips: numbers are written as the shortest decimal that reads back as the same
float64 (``repr``); positions are converted between m and mm by shifting that decimal's point
(m → mm) and by correctly rounding the file's decimal divided by 1000 (mm → m), so write → read
returns exactly the metres given and read → write → read exactly the metres read. Output is
deterministic (same motions → same bytes). What the formats cannot hold is not written:

* a marker with any NaN coordinate is missing in that frame (read back as all NaN), and a
  marker missing in every frame disappears; a frame whose root pose or joint angles hold NaN
  (not fitted) has no ``ModelPose`` or ``Kinematic`` measurement (MMM 2.0; the sensors keep
  their own time steps);
* legacy files carry no markers and no sensor streams (writing a motion with sensor streams
  as legacy is an error), MMM 2.0 files no CoM, angular momentum or joint velocities
  and accelerations: those arrays are left out when writing the other format;
* a ``ModelPose`` or ``MoCapMarker`` sensor without measurements (e.g. the empty
  ``MoCapMarker`` of the real files' ``kitchen_sideboard``) is not written;
* absent legacy joint velocities and accelerations are written as zeros (as MMMTools does) and
  read back as zeros.
"""

from __future__ import annotations

import heapq
import itertools
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Literal

import numpy as np

from motiondb.errors import InputError
from motiondb.files import write_atomic

JOINT_SUFFIX = "_joint"
"""The suffix of MMM's joint names (``BPx_joint``), which MotionDB's names lack (``BPx``)."""
_SENSOR_VERSION = "1.0"
_XML_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
_XML_INVALID = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")

Version = Literal["2.0", "legacy"]


SENSOR_ELEMENTS: dict[str, tuple[str, ...]] = {
    "ForcePlate": ("Force", "Torque", "CoP"),
    "Force": ("Force",),
    "IMU": ("Acceleration", "AngularVelocity"),
}
"""MotionDB's MMM sensor types and their measurement elements (3 values each)."""
_MM_ELEMENTS = frozenset({"CoP"})


@dataclass(frozen=True)
class SensorStream:
    """A force plate, force sensor or IMU stream of a motion, SI units.

    ``kind`` is a key of :data:`SENSOR_ELEMENTS`; ``values`` maps some of its elements to
    (len(times_s), 3) arrays (NaN where missing): ``Force`` N, ``Torque`` N·m, ``CoP`` m,
    ``Acceleration`` m/s², ``AngularVelocity`` rad/s.
    """

    kind: str
    name: str
    times_s: np.ndarray
    values: Mapping[str, np.ndarray]

    @classmethod
    def create(
        cls, kind: str, name: str, times_s: object, values: Mapping[str, object]
    ) -> SensorStream:
        """A checked stream (arrays copied to float64); InputError naming the problem."""
        stream = cls(
            kind, name, np.array(times_s, dtype=float),
            {k: np.array(v, dtype=float) for k, v in values.items()},
        )
        try:
            _check_stream(stream, "sensor_streams")
        except _Invalid as exc:
            raise InputError(None, exc.problem, field=exc.field) from None
        return stream


def _check_stream(stream: SensorStream, where: str) -> None:
    if stream.kind not in SENSOR_ELEMENTS:
        raise _Invalid(f"{where}.kind", f"{stream.kind!r}, expected one of "
                                        f"{', '.join(SENSOR_ELEMENTS)}")
    _check_text(f"{where}.name", stream.name)
    _check_shape(f"{where}.times_s", stream.times_s, (None,))
    for key, value in stream.values.items():
        if key not in SENSOR_ELEMENTS[stream.kind]:
            raise _Invalid(f"{where}.values", f"{key!r} is not an element of a {stream.kind} "
                                              f"sensor ({', '.join(SENSOR_ELEMENTS[stream.kind])})")
        _check_shape(f"{where}.values[{key!r}]", value, (stream.times_s.shape[0], 3))


def _empty(*shape: int) -> np.ndarray:
    return np.empty(shape)


@dataclass(frozen=True)
class MMMMotion:
    """One ``<Motion>``: model size, root pose, joint angles and markers, SI units.

    Each sensor has its own time axis (s): ``pose_times_s`` for ``root_position_m`` (n, 3, m)
    and ``root_rpy_rad`` (n, 3: roll, pitch, yaw as in the file); ``joint_times_s`` for
    ``joint_angles_rad`` (k, len(joint_names)); ``marker_times_s`` for ``markers_m``
    (m, len(marker_names), 3, NaN where a marker is missing). A sensor absent from the file
    leaves its arrays empty (zero rows).

    ``processor`` holds the ``ModelProcessorConfig`` entries as stored (``Height`` m, ``Mass``
    kg, ``HandLength`` …); ``height_m`` and ``mass_kg`` repeat the first two.
    ``kinematic_sensors`` gives how many of ``joint_names`` each ``Kinematic`` sensor holds,
    in order (the reader and :meth:`create` fill it; empty: all joints in one sensor).

    Legacy files only (on the pose time axis, zero rows when absent; a frame without the
    element is a row of NaN): ``com_m`` (n, 3) — the ``<CoM>`` element, the whole-body centre
    of mass, stored in mm, here in m; ``angular_momentum`` (n, 3) — the ``<AngularMomentum>``
    element, copied unconverted: the file does not state its unit (MMMTools' computation,
    Simox units; the magnitudes of the reference file fit the whole-body angular momentum about
    the CoM in 10⁻³ kg·m²/s); ``joint_velocities_rad_s`` and ``joint_accelerations_rad_s2``
    (n, len(joint_names)), which MMMTools usually fills with zeros.

    Build one with :meth:`create`; :func:`read_mmm` returns them.
    """

    name: str
    model_path: str
    height_m: float | None
    mass_kg: float | None
    processor: dict[str, float]
    pose_times_s: np.ndarray
    root_position_m: np.ndarray
    root_rpy_rad: np.ndarray
    joint_times_s: np.ndarray
    joint_names: tuple[str, ...]
    joint_angles_rad: np.ndarray
    marker_times_s: np.ndarray
    marker_names: tuple[str, ...]
    markers_m: np.ndarray = field(repr=False)
    motion_type: str | None = "object"
    synchronized: bool | None = True
    processor_type: str = "Winter"
    kinematic_sensors: tuple[int, ...] = ()
    com_m: np.ndarray = field(default_factory=lambda: _empty(0, 3), repr=False)
    angular_momentum: np.ndarray = field(default_factory=lambda: _empty(0, 3), repr=False)
    joint_velocities_rad_s: np.ndarray = field(default_factory=lambda: _empty(0, 0), repr=False)
    joint_accelerations_rad_s2: np.ndarray = field(default_factory=lambda: _empty(0, 0), repr=False)
    sensor_streams: tuple[SensorStream, ...] = ()

    @classmethod
    def create(
        cls,
        name: str,
        *,
        times_s: object = None,
        root_position_m: object = None,
        root_rpy_rad: object = None,
        joint_names: Iterable[str] = (),
        joint_angles_rad: object = None,
        marker_names: Iterable[str] = (),
        markers_m: object = None,
        model_path: str = "",
        height_m: float | None = None,
        mass_kg: float | None = None,
        processor: Mapping[str, float] | None = None,
        pose_times_s: object = None,
        joint_times_s: object = None,
        marker_times_s: object = None,
        com_m: object = None,
        angular_momentum: object = None,
        joint_velocities_rad_s: object = None,
        joint_accelerations_rad_s2: object = None,
        motion_type: str | None = "object",
        synchronized: bool | None = True,
        processor_type: str = "Winter",
        kinematic_sensors: Iterable[int] = (),
        sensor_streams: Iterable[SensorStream] = (),
    ) -> MMMMotion:
        """A checked motion from explicit arrays (copied to float64), SI units.

        ``times_s`` is the time axis of every sensor given without its own
        (``pose_times_s``, ``joint_times_s``, ``marker_times_s``). A sensor is present when its
        data is given: ``root_position_m`` with ``root_rpy_rad`` (n, 3 each; roll, pitch,
        yaw), ``joint_angles_rad`` (k, len(joint_names)), ``markers_m`` (m, len(marker_names),
        3; NaN = missing). ``height_m``/``mass_kg`` become the processor's ``Height``/``Mass``
        (``processor`` adds entries such as ``HandLength``). Joint names without ``_joint``.

        Raises :class:`InputError` naming the parameter when shapes or values do not fit.

        >>> m = MMMMotion.create("box", times_s=[0.0, 0.1], root_position_m=[[0, 0, 1]] * 2,
        ...                      root_rpy_rad=np.zeros((2, 3)))
        >>> m.root_position_m.shape, m.joint_angles_rad.shape
        ((2, 3), (0, 0))
        """
        try:
            entries = _merge_processor(height_m, mass_kg, processor)
            joints = tuple(joint_names)
            markers = tuple(marker_names)
            if (root_position_m is None) != (root_rpy_rad is None):
                raise _Invalid("root_rpy_rad", "give root_position_m and root_rpy_rad together")
            pose_t, position = _sensor_arrays(
                "root_position_m", root_position_m, "pose_times_s", pose_times_s, times_s, (3,)
            )
            _, rpy = _sensor_arrays(
                "root_rpy_rad", root_rpy_rad, "pose_times_s", pose_times_s, times_s, (3,)
            )
            joint_t, angles = _sensor_arrays(
                "joint_angles_rad",
                joint_angles_rad,
                "joint_times_s",
                joint_times_s,
                times_s,
                (len(joints),),
            )
            marker_t, positions = _sensor_arrays(
                "markers_m",
                markers_m,
                "marker_times_s",
                marker_times_s,
                times_s,
                (len(markers), 3),
            )
            motion = cls(
                name=name,
                model_path=model_path,
                height_m=entries.get("Height"),
                mass_kg=entries.get("Mass"),
                processor=entries,
                pose_times_s=pose_t,
                root_position_m=position,
                root_rpy_rad=rpy,
                joint_times_s=joint_t,
                joint_names=joints,
                joint_angles_rad=angles,
                marker_times_s=marker_t,
                marker_names=markers,
                markers_m=positions,
                motion_type=motion_type,
                synchronized=synchronized,
                processor_type=processor_type,
                kinematic_sensors=tuple(int(k) for k in kinematic_sensors)
                or ((len(joints),) if joints or joint_t.size else ()),
                com_m=_optional("com_m", com_m, (0, 3)),
                angular_momentum=_optional("angular_momentum", angular_momentum, (0, 3)),
                joint_velocities_rad_s=_optional(
                    "joint_velocities_rad_s", joint_velocities_rad_s, (0, len(joints))
                ),
                joint_accelerations_rad_s2=_optional(
                    "joint_accelerations_rad_s2", joint_accelerations_rad_s2, (0, len(joints))
                ),
                sensor_streams=tuple(sensor_streams),
            )
            _check_motion(motion)
        except _Invalid as exc:
            raise InputError(None, exc.problem, field=exc.field) from None
        return motion


class _Invalid(Exception):
    """A problem with a motion given to the writer; turned into an InputError naming the file."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(problem)
        self.field = field
        self.problem = problem


# --------------------------------------------------------------------------- numbers


def format_number(value: float) -> str:
    """Shortest decimal that reads back as the same float64, ``0`` rather than ``0.0``."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def format_mm(value_m: float) -> str:
    """Millimetres whose exact decimal / 1000 rounds to ``value_m``: the shortest decimal of
    ``value_m`` with its point moved three places (as text; exponent forms through Decimal)."""
    text = repr(float(value_m))
    if not math.isfinite(value_m):
        return text
    if "e" in text:
        mm = Decimal(text).scaleb(3)
        if mm.is_zero():
            return "-0" if mm.is_signed() else "0"
        return format(mm, "f" if -7 <= mm.adjusted() <= 21 else "e")
    sign, digits = ("-", text[1:]) if text[0] == "-" else ("", text)
    whole, _, fraction = digits.partition(".")
    fraction = fraction.ljust(3, "0")
    integer, rest = (whole + fraction[:3]).lstrip("0"), fraction[3:].rstrip("0")
    if not integer and not rest:
        return sign + "0"
    return sign + (integer or "0") + ("." + rest if rest else "")


def _row(values: np.ndarray) -> str:
    return " ".join(format_number(v) for v in values.tolist())


def _row_mm(values_m: np.ndarray) -> str:
    return " ".join(format_mm(v) for v in values_m.tolist())


def _mm_to_m(token: str) -> float:
    """The file's millimetres as metres: the decimal divided by 1000, correctly rounded."""
    try:
        return float(token + "e-3")  # exact decimal shift, then one correct rounding
    except ValueError:
        return float(Decimal(token).scaleb(-3))  # exponent, nan, inf


def _floats(text: str | None, path: Path, where: str, *, mm: bool = False) -> np.ndarray:
    tokens = (text or "").split()
    try:
        return np.array([_mm_to_m(v) for v in tokens] if mm else [float(v) for v in tokens])
    except (ValueError, InvalidOperation):
        raise InputError(path, f"expected numbers, found {text!r}", field=where) from None


def _vector(text: str | None, path: Path, where: str, size: int, *, mm: bool = False) -> np.ndarray:
    values = _floats(text, path, where, mm=mm)
    if values.size != size:
        found = "nothing" if text is None else f"{values.size} values"
        raise InputError(path, f"expected {size} values, found {found}", field=where)
    return values


def _timestep(value: str | None, path: Path, where: str) -> float:
    if value is None:
        raise InputError(path, "missing timestep", field=where)
    return float(_vector(value, path, where, 1)[0])


# --------------------------------------------------------------------------- reading


def _joint(name: str) -> str:
    return name.removesuffix(JOINT_SUFFIX)


def _processor(owner: ET.Element | None, path: Path) -> tuple[dict[str, float], str]:
    config = None if owner is None else owner.find("ModelProcessorConfig")
    if config is None:
        return {}, "Winter"
    entries = {
        child.tag: float(_vector(child.text, path, f"ModelProcessorConfig/{child.tag}", 1)[0])
        for child in config
    }
    return entries, config.get("type", "")


def _pose_sensor(sensor: ET.Element, path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    times, positions, rotations = [], [], []
    for m in sensor.iter("Measurement"):
        times.append(_timestep(m.get("timestep"), path, "ModelPose/Measurement"))
        positions.append(
            _vector(m.findtext("RootPosition"), path, "ModelPose/RootPosition", 3, mm=True)
        )
        rotations.append(_vector(m.findtext("RootRotation"), path, "ModelPose/RootRotation", 3))
    return (
        np.array(times),
        np.array(positions).reshape(-1, 3),
        np.array(rotations).reshape(-1, 3),
    )


def _kinematic_sensor(sensor: ET.Element, path: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    names = [_joint(j.get("name", "")) for j in sensor.iter("Joint")]
    times, values = [], []
    for m in sensor.iter("Measurement"):
        times.append(_timestep(m.get("timestep"), path, "Kinematic/Measurement"))
        row = _floats(m.findtext("JointPosition"), path, "Kinematic/JointPosition")
        if row.size != len(names):
            raise InputError(
                path,
                f"{row.size} joint values for {len(names)} joints",
                field="Kinematic/JointPosition",
            )
        values.append(row)
    return np.array(times), names, np.array(values).reshape(len(times), len(names))


def _merged_order(sequences: list[list[str]]) -> list[str]:
    """One order of names consistent with every frame's order (the writer's order).

    Frames may lack markers, so a marker first seen late can still belong in front; ties and
    inconsistent files fall back to the order of first appearance.
    """
    first: dict[str, int] = {}
    after: dict[str, set[str]] = {}
    before_count: dict[str, int] = {}
    for names in sequences:
        for n in names:
            if n not in first:
                first[n] = len(first)
                after[n] = set()
                before_count[n] = 0
        for a, b in itertools.pairwise(names):
            if b not in after[a]:
                after[a].add(b)
                before_count[b] += 1
    ready = [(rank, n) for n, rank in first.items() if before_count[n] == 0]
    heapq.heapify(ready)
    order = []
    while ready:
        _, n = heapq.heappop(ready)
        order.append(n)
        for b in after[n]:
            before_count[b] -= 1
            if before_count[b] == 0:
                heapq.heappush(ready, (first[b], b))
    return order if len(order) == len(first) else list(first)


def _marker_sensor(sensor: ET.Element, path: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    frames: list[dict[str, np.ndarray]] = []
    times = []
    for m in sensor.iter("Measurement"):
        times.append(_timestep(m.get("timestep"), path, "MoCapMarker/Measurement"))
        frame: dict[str, np.ndarray] = {}
        for p in m.iter("MarkerPosition"):
            name = p.get("name", "")
            if name in frame:
                raise InputError(
                    path,
                    f"marker {name!r} twice at timestep {times[-1]}",
                    field="MoCapMarker/MarkerPosition",
                )
            frame[name] = _vector(p.text, path, f"MoCapMarker/MarkerPosition[{name}]", 3, mm=True)
        frames.append(frame)
    names = _merged_order([list(f) for f in frames])
    data = np.full((len(frames), len(names), 3), np.nan)
    index = {n: i for i, n in enumerate(names)}
    for t, f in enumerate(frames):
        for n, v in f.items():
            data[t, index[n]] = v
    return np.array(times), names, data


def _merge_kinematics(
    parts: list[tuple[np.ndarray, list[str], np.ndarray]],
) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
    if not parts:
        return np.empty(0), (), np.empty((0, 0))
    times = parts[0][0]
    names: list[str] = []
    columns = []
    for part_times, part_names, values in parts:
        if part_times.shape != times.shape or not np.allclose(part_times, times):
            raise ValueError("Kinematic sensors with different time steps")
        names += part_names
        columns.append(values)
    return times, tuple(names), np.hstack(columns)


def _synchronized(value: str | None) -> bool | None:
    return None if value is None else value.strip().lower() in ("true", "1")


def _motion_v2(element: ET.Element, path: Path) -> MMMMotion:
    model = element.find("Model")
    processor, processor_type = _processor(model, path)
    pose = (np.empty(0), np.empty((0, 3)), np.empty((0, 3)))
    kinematic: list[tuple[np.ndarray, list[str], np.ndarray]] = []
    markers: tuple[np.ndarray, list[str], np.ndarray] = (np.empty(0), [], np.empty((0, 0, 3)))
    streams: list[SensorStream] = []
    for sensor in element.iter("Sensor"):
        kind = sensor.get("type")
        if kind == "ModelPose":
            pose = _pose_sensor(sensor, path)
        elif kind == "Kinematic":
            kinematic.append(_kinematic_sensor(sensor, path))
        elif kind == "MoCapMarker":
            markers = _marker_sensor(sensor, path)
        elif kind in SENSOR_ELEMENTS:
            streams.append(_stream_sensor(sensor, kind, path))
    try:
        joint_times, joint_names, angles = _merge_kinematics(kinematic)
    except ValueError as exc:
        raise InputError(path, str(exc), field=f"Motion[{element.get('name')}]") from None
    return MMMMotion(
        name=element.get("name", ""),
        model_path=(model.get("path", "") if model is not None else ""),
        height_m=processor.get("Height"),
        mass_kg=processor.get("Mass"),
        processor=processor,
        pose_times_s=pose[0],
        root_position_m=pose[1],
        root_rpy_rad=pose[2],
        joint_times_s=joint_times,
        joint_names=joint_names,
        joint_angles_rad=angles,
        marker_times_s=markers[0],
        marker_names=tuple(markers[1]),
        markers_m=markers[2],
        motion_type=element.get("type"),
        synchronized=_synchronized(element.get("synchronized")),
        processor_type=processor_type,
        kinematic_sensors=tuple(len(part[1]) for part in kinematic),
        joint_velocities_rad_s=np.empty((0, len(joint_names))),
        joint_accelerations_rad_s2=np.empty((0, len(joint_names))),
        sensor_streams=tuple(streams),
    )


def _stream_sensor(sensor: ET.Element, kind: str, path: Path) -> SensorStream:
    """A ForcePlate / Force / IMU sensor: NaN rows where a measurement lacks an element."""
    name = sensor.get("name", "")
    where = f"Sensor[{kind} {name}]"
    times, rows = [], []
    for measurement in sensor.iter("Measurement"):
        times.append(_timestep(measurement.get("timestep"), path, where))
        row = {}
        for element in measurement:
            if element.tag in SENSOR_ELEMENTS[kind]:
                row[element.tag] = _vector(element.text, path, f"{where}.{element.tag}", 3,
                                           mm=element.tag in _MM_ELEMENTS)
        rows.append(row)
    present = [e for e in SENSOR_ELEMENTS[kind] if any(e in r for r in rows)]
    values = {
        e: np.array([r.get(e, np.full(3, np.nan)) for r in rows]).reshape(len(rows), 3)
        for e in present
    }
    return SensorStream(kind, name, np.array(times, dtype=float), values)


def _optional_rows(rows: list[np.ndarray | None], width: int) -> np.ndarray:
    """Per-frame optional vectors: zero rows when no frame has one, NaN rows where missing."""
    if all(r is None for r in rows):
        return np.empty((0, width))
    filled = [np.full(width, np.nan) if r is None else r for r in rows]
    return np.array(filled).reshape(len(rows), width)


def _motion_legacy(element: ET.Element, path: Path) -> MMMMotion:
    processor, processor_type = _processor(element, path)
    names = tuple(_joint(j.get("name", "")) for j in element.findall("JointOrder/Joint"))
    n = len(names)
    times, positions, rotations, angles = [], [], [], []
    optional: dict[str, list[np.ndarray | None]] = {
        "CoM": [],
        "AngularMomentum": [],
        "JointVelocity": [],
        "JointAcceleration": [],
    }
    sizes = {"CoM": 3, "AngularMomentum": 3, "JointVelocity": n, "JointAcceleration": n}
    for frame in element.iter("MotionFrame"):
        times.append(_timestep(frame.findtext("Timestep"), path, "MotionFrame/Timestep"))
        positions.append(
            _vector(frame.findtext("RootPosition"), path, "MotionFrame/RootPosition", 3, mm=True)
        )
        rotations.append(
            _vector(frame.findtext("RootRotation"), path, "MotionFrame/RootRotation", 3)
        )
        row = _floats(frame.findtext("JointPosition"), path, "MotionFrame/JointPosition")
        if row.size != n:
            raise InputError(
                path,
                f"{row.size} joint values for {n} joints",
                field="MotionFrame/JointPosition",
            )
        angles.append(row)
        for tag, rows in optional.items():
            text = frame.findtext(tag)
            where = f"MotionFrame/{tag}"
            rows.append(
                None if text is None else _vector(text, path, where, sizes[tag], mm=tag == "CoM")
            )
    model_file = element.findtext("Model/File") or ""
    t = np.array(times)
    return MMMMotion(
        name=element.get("name", ""),
        model_path=model_file,
        height_m=processor.get("Height"),
        mass_kg=processor.get("Mass"),
        processor=processor,
        pose_times_s=t,
        root_position_m=np.array(positions).reshape(-1, 3),
        root_rpy_rad=np.array(rotations).reshape(-1, 3),
        joint_times_s=t.copy() if n else np.empty(0),  # an object: no joints, as in MMM 2.0
        joint_names=names,
        joint_angles_rad=np.array(angles).reshape(len(t), n) if n else np.empty((0, 0)),
        marker_times_s=np.empty(0),
        marker_names=(),
        markers_m=np.empty((0, 0, 3)),
        processor_type=processor_type,
        kinematic_sensors=(n,) if n else (),
        com_m=_optional_rows(optional["CoM"], 3),
        angular_momentum=_optional_rows(optional["AngularMomentum"], 3),
        joint_velocities_rad_s=_optional_rows(optional["JointVelocity"], n),
        joint_accelerations_rad_s2=_optional_rows(optional["JointAcceleration"], n),
    )


def _parse_root(root: ET.Element, path: Path) -> list[MMMMotion]:
    if root.tag != "MMM":
        raise InputError(path, f"expected an <MMM> root element, found <{root.tag}>")
    legacy = root.get("version") is None and root.find("Motion/MotionFrames") is not None
    reader = _motion_legacy if legacy else _motion_v2
    return [reader(m, path) for m in root.findall("Motion")]


def read_mmm(path: str | Path) -> list[MMMMotion]:
    """All motions of an MMM XML file (MMM 2.0 or legacy), in file order.

    Raises :class:`InputError` naming the file (and element) when it is not MMM XML or its
    values do not fit (counts, numbers, timesteps).
    """
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(path, f"not a readable MMM XML file ({exc})") from None
    return _parse_root(root, path)


def parse_mmm(text: str | bytes, source: str | Path = "<string>") -> list[MMMMotion]:
    """The motions of MMM XML text, as :func:`read_mmm`; errors name ``source``."""
    path = Path(source)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(path, f"not MMM XML ({exc})") from None
    return _parse_root(root, path)


# --------------------------------------------------------------------------- checking


def _array(field_name: str, value: object) -> np.ndarray | None:
    if value is None:
        return None
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _Invalid(field_name, "must be an array of numbers") from None


def _sensor_arrays(
    field_name: str,
    data: object,
    times_name: str,
    own_times: object,
    times: object,
    trailing: tuple[int, ...],
) -> tuple[np.ndarray, np.ndarray]:
    values = _array(field_name, data)
    if values is None:
        return np.empty(0), np.empty((0, *trailing))
    stamps = own_times if own_times is not None else times
    if stamps is None:
        raise _Invalid(field_name, f"given without {times_name} or times_s")
    t = _array(times_name if own_times is not None else "times_s", stamps)
    assert t is not None
    if values.size == 0 and values.ndim != 1 + len(trailing):
        values = values.reshape(0, *trailing)
    return t, values


def _optional(field_name: str, value: object, empty: tuple[int, ...]) -> np.ndarray:
    array = _array(field_name, value)
    return np.empty(empty) if array is None else array


def _merge_processor(
    height_m: float | None, mass_kg: float | None, processor: Mapping[str, float] | None
) -> dict[str, float]:
    extra = dict(processor or {})
    entries: dict[str, float] = {}
    for key, value in (("Height", height_m), ("Mass", mass_kg)):
        if value is not None:
            if key in extra and float(extra[key]) != float(value):
                raise _Invalid(f"processor[{key!r}]", f"{extra[key]} differs from {value}")
            entries[key] = float(value)
        elif key in extra:
            entries[key] = float(extra[key])
    for key, value in extra.items():
        if key not in entries:
            try:
                entries[key] = float(value)
            except (TypeError, ValueError):
                raise _Invalid(f"processor[{key!r}]", f"{value!r} is not a number") from None
    return entries


def _check_text(field_name: str, value: object) -> str:
    if not isinstance(value, str):
        raise _Invalid(field_name, f"must be a string, got {type(value).__name__}")
    if _XML_INVALID.search(value):
        raise _Invalid(field_name, f"{value!r} holds characters XML cannot carry")
    return value


def _check_names(field_name: str, names: Sequence[str]) -> None:
    seen: set[str] = set()
    for i, name in enumerate(names):
        _check_text(f"{field_name}[{i}]", name)
        if not name:
            raise _Invalid(f"{field_name}[{i}]", "is empty")
        if name in seen:
            raise _Invalid(field_name, f"{name!r} occurs more than once")
        seen.add(name)


def _check_shape(field_name: str, value: np.ndarray, shape: tuple[int | None, ...]) -> None:
    if not isinstance(value, np.ndarray) or value.ndim != len(shape):
        got = getattr(value, "shape", type(value).__name__)
        raise _Invalid(field_name, f"expected shape {_shape(shape)}, got {got}")
    if any(want is not None and got != want for got, want in zip(value.shape, shape, strict=True)):
        raise _Invalid(field_name, f"expected shape {_shape(shape)}, got {value.shape}")
    if value.dtype.kind not in "fiu":
        raise _Invalid(field_name, f"must hold real numbers, got dtype {value.dtype}")


def _shape(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("·" if s is None else str(s) for s in shape) + ")"


def _check_motion(m: MMMMotion) -> None:
    """Everything the writers rely on; raises _Invalid naming the field."""
    _check_text("name", m.name)
    _check_text("model_path", m.model_path)
    if m.motion_type is not None:
        _check_text("motion_type", m.motion_type)
    _check_text("processor_type", m.processor_type)
    entries = _merge_processor(m.height_m, m.mass_kg, m.processor)
    for key in entries:
        if not isinstance(key, str) or not _XML_NAME.match(key):
            raise _Invalid("processor", f"{key!r} is not an XML element name")
    for key, value in (("Height", m.height_m), ("Mass", m.mass_kg)):
        if value is None and key in m.processor:
            raise _Invalid(f"processor[{key!r}]", f"given but {key.lower()} field is None")

    _check_shape("pose_times_s", m.pose_times_s, (None,))
    n_pose = m.pose_times_s.shape[0]
    _check_shape("root_position_m", m.root_position_m, (n_pose, 3))
    _check_shape("root_rpy_rad", m.root_rpy_rad, (n_pose, 3))

    _check_names("joint_names", m.joint_names)
    n_joints = len(m.joint_names)
    _check_shape("joint_times_s", m.joint_times_s, (None,))
    _check_shape("joint_angles_rad", m.joint_angles_rad, (m.joint_times_s.shape[0], n_joints))
    groups = m.kinematic_sensors
    if not all(isinstance(k, int | np.integer) for k in groups):
        raise _Invalid("kinematic_sensors", f"{groups} must be joint counts (integers)")
    if groups and (any(k < 0 for k in groups) or sum(groups) != n_joints):
        raise _Invalid("kinematic_sensors", f"{groups} do not split {n_joints} joints into sensors")

    _check_names("marker_names", m.marker_names)
    _check_shape("marker_times_s", m.marker_times_s, (None,))
    _check_shape("markers_m", m.markers_m, (m.marker_times_s.shape[0], len(m.marker_names), 3))

    for i, stream in enumerate(m.sensor_streams):
        if not isinstance(stream, SensorStream):
            raise _Invalid(f"sensor_streams[{i}]", "expected a SensorStream")
        _check_stream(stream, f"sensor_streams[{i}]")

    # legacy per-frame extras: absent (zero rows) or one row per root pose
    for key, width in (
        ("com_m", 3),
        ("angular_momentum", 3),
        ("joint_velocities_rad_s", n_joints),
        ("joint_accelerations_rad_s2", n_joints),
    ):
        value = getattr(m, key)
        if not (isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == 0):
            _check_shape(key, value, (n_pose, width))


def _frames_legacy(m: MMMMotion) -> int:
    """Number of legacy frames: root pose and joints share one time axis."""
    if m.joint_names and not np.array_equal(m.joint_times_s, m.pose_times_s):
        raise _Invalid(
            "joint_times_s", "legacy MMM needs joint angles at the times of the root pose"
        )
    return m.pose_times_s.shape[0]


# --------------------------------------------------------------------------- writing


def _attr(value: str) -> str:
    return (
        value.replace("&", "&amp;")
        .replace("<", "&lt;")
        .replace(">", "&gt;")
        .replace('"', "&quot;")
        .replace("\t", "&#9;")
        .replace("\n", "&#10;")
        .replace("\r", "&#13;")
    )


def _text(value: str) -> str:
    return (
        value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace("\r", "&#13;")
    )


def _element(indent: int, tag: str, text: str, attrs: str = "") -> str:
    tabs = "\t" * indent
    return f"{tabs}<{tag}{attrs}/>" if not text else f"{tabs}<{tag}{attrs}>{text}</{tag}>"


def _processor_lines(m: MMMMotion, indent: int) -> list[str]:
    entries = _merge_processor(m.height_m, m.mass_kg, m.processor)
    if not entries:
        return []
    tabs = "\t" * indent
    kind = f' type="{_attr(m.processor_type)}"' if m.processor_type else ""
    return [
        f"{tabs}<ModelProcessorConfig{kind}>",
        *(_element(indent + 1, key, format_number(value)) for key, value in entries.items()),
        f"{tabs}</ModelProcessorConfig>",
    ]


def _sensor(
    kind: str, configuration: list[str], measurements: list[str], name: str | None = None
) -> list[str]:
    named = "" if name is None else f' name="{_attr(name)}"'
    lines = [f'\t\t\t<Sensor type="{kind}"{named} version="{_SENSOR_VERSION}">']
    if configuration:
        lines += ["\t\t\t\t<Configuration>", *configuration, "\t\t\t\t</Configuration>"]
    else:
        lines.append("\t\t\t\t<Configuration/>")
    if measurements:
        lines += ["\t\t\t\t<Data>", *measurements, "\t\t\t\t</Data>"]
    else:
        lines.append("\t\t\t\t<Data/>")
    lines.append("\t\t\t</Sensor>")
    return lines


def _measurement(time_s: float, children: list[str]) -> list[str]:
    head = f'\t\t\t\t\t<Measurement timestep="{format_number(time_s)}"'
    if not children:
        return [head + "/>"]
    return [head + ">", *children, "\t\t\t\t\t</Measurement>"]


def _motion_lines_v2(m: MMMMotion) -> list[str]:
    attrs = f' name="{_attr(m.name)}"'
    if m.motion_type is not None:
        attrs += f' type="{_attr(m.motion_type)}"'
    if m.synchronized is not None:
        attrs += f' synchronized="{"true" if m.synchronized else "false"}"'
    lines = [f"\t<Motion{attrs}>"]
    model = f'\t\t<Model path="{_attr(m.model_path)}"'
    processor = _processor_lines(m, 3)
    lines += [model + ">", *processor, "\t\t</Model>"] if processor else [model + "/>"]

    sensors: list[str] = []
    if m.pose_times_s.shape[0]:
        data = []
        for t, p, r in zip(m.pose_times_s, m.root_position_m, m.root_rpy_rad, strict=True):
            if not (np.isfinite(p).all() and np.isfinite(r).all()):
                continue  # a frame that was not fitted has no pose
            data += _measurement(
                t,
                [
                    _element(6, "RootPosition", _row_mm(p)),
                    _element(6, "RootRotation", _row(r)),
                ],
            )
        sensors += _sensor("ModelPose", [], data)
    groups = m.kinematic_sensors
    if not groups and (m.joint_names or m.joint_times_s.shape[0]):
        groups = (len(m.joint_names),)
    start = 0
    for size in groups:
        stop = start + size
        configuration = [
            f'\t\t\t\t\t<Joint name="{_attr(name + JOINT_SUFFIX)}"/>'
            for name in m.joint_names[start:stop]
        ]
        data = []
        for t, row in zip(m.joint_times_s, m.joint_angles_rad[:, start:stop], strict=True):
            if np.isfinite(row).all():  # a frame that was not fitted has no joint angles
                data += _measurement(t, [_element(6, "JointPosition", _row(row))])
        sensors += _sensor("Kinematic", configuration, data)
        start = stop
    if m.marker_names or m.marker_times_s.shape[0]:
        names = [_attr(n) for n in m.marker_names]
        present = ~np.isnan(m.markers_m).any(axis=2)
        data = []
        for t, frame, ok in zip(m.marker_times_s, m.markers_m, present, strict=True):
            data += _measurement(
                t,
                [
                    f'\t\t\t\t\t\t<MarkerPosition name="{names[i]}">{_row_mm(frame[i])}'
                    "</MarkerPosition>"
                    for i in np.flatnonzero(ok)
                ],
            )
        sensors += _sensor("MoCapMarker", [], data)
    for stream in m.sensor_streams:
        data = []
        for i, t in enumerate(stream.times_s):
            children = []
            for key in SENSOR_ELEMENTS[stream.kind]:
                value = stream.values.get(key)
                if value is not None and not np.isnan(value[i]).any():
                    text = _row_mm(value[i]) if key in _MM_ELEMENTS else _row(value[i])
                    children.append(_element(6, key, text))
            data += _measurement(t, children)
        sensors += _sensor(stream.kind, [], data, stream.name)
    lines += ["\t\t<Sensors>", *sensors, "\t\t</Sensors>"] if sensors else ["\t\t<Sensors/>"]
    lines.append("\t</Motion>")
    return lines


def _motion_lines_legacy(m: MMMMotion) -> list[str]:
    if m.sensor_streams:
        raise _Invalid("sensor_streams", "the legacy format cannot hold sensor streams; "
                                         "write MMM 2.0")
    n = _frames_legacy(m)
    lines = [
        f'\t<Motion name="{_attr(m.name)}">',
        "\t\t<Model>",
        _element(3, "File", _text(m.model_path)),
        "\t\t</Model>",
        *_processor_lines(m, 2),
    ]
    if m.joint_names:
        lines += [
            "\t\t<JointOrder>",
            *(f'\t\t\t<Joint name="{_attr(j + JOINT_SUFFIX)}"/>' for j in m.joint_names),
            "\t\t</JointOrder>",
        ]
    else:
        lines.append("\t\t<JointOrder/>")
    zeros = " ".join(["0"] * len(m.joint_names))

    def optional(tag: str, values: np.ndarray, i: int, *, mm: bool = False) -> list[str]:
        if values.shape[0] == 0:
            return []
        row = values[i]
        if row.size and np.isnan(row).all():
            return []  # the frame had no such element
        return [_element(4, tag, _row_mm(row) if mm else _row(row))]

    def rates(tag: str, values: np.ndarray, i: int) -> list[str]:
        if values.shape[0] == 0:  # MMMTools writes zeros when it has none
            return [_element(4, tag, zeros)] if m.joint_names else []
        return optional(tag, values, i)

    frames: list[str] = []
    for i in range(n):
        frames += [
            "\t\t\t<MotionFrame>",
            _element(4, "Timestep", format_number(m.pose_times_s[i])),
            *optional("AngularMomentum", m.angular_momentum, i),
            *optional("CoM", m.com_m, i, mm=True),
            _element(4, "RootPosition", _row_mm(m.root_position_m[i])),
            _element(4, "RootRotation", _row(m.root_rpy_rad[i])),
            _element(4, "JointPosition", _row(m.joint_angles_rad[i]) if m.joint_names else ""),
            *rates("JointVelocity", m.joint_velocities_rad_s, i),
            *rates("JointAcceleration", m.joint_accelerations_rad_s2, i),
            "\t\t\t</MotionFrame>",
        ]
    lines += (
        ["\t\t<MotionFrames>", *frames, "\t\t</MotionFrames>"]
        if frames
        else ["\t\t<MotionFrames/>"]
    )
    lines.append("\t</Motion>")
    return lines


def _document(
    motions: MMMMotion | Iterable[MMMMotion],
    version: str,
    name: str | None,
    path: Path | None,
) -> str:
    items = [motions] if isinstance(motions, MMMMotion) else list(motions)
    lines: list[str]
    try:
        if version == "2.0":
            root = ' version="2.0"'
            if name is not None:
                root += f' name="{_attr(_check_text("name", name))}"'
            lines = [f"<MMM{root}>"]
        elif version == "legacy":
            lines = ['<?xml version="1.0"?>', "<MMM>"]
        else:
            raise _Invalid("version", f"{version!r}, expected '2.0' or 'legacy'")
        for i, motion in enumerate(items):
            where = f"motions[{i}]"
            if not isinstance(motion, MMMMotion):
                raise _Invalid(where, f"expected an MMMMotion, got {type(motion).__name__}")
            try:
                _check_motion(motion)
                if version == "2.0":
                    lines += _motion_lines_v2(motion)
                else:
                    lines += _motion_lines_legacy(motion)
            except _Invalid as exc:
                raise _Invalid(f"{where} ({motion.name!r}).{exc.field}", exc.problem) from None
    except _Invalid as exc:
        raise InputError(path, exc.problem, field=exc.field) from None
    lines.append("</MMM>")
    return "\n".join(lines) + "\n"


def mmm_to_string(
    motions: MMMMotion | Iterable[MMMMotion],
    *,
    version: Version = "2.0",
    name: str | None = None,
) -> str:
    """The MMM XML text of ``motions`` (MMM 2.0 or ``"legacy"``), as :func:`write_mmm` writes.

    ``name`` is the ``<MMM name>`` attribute of an MMM 2.0 file (none by default).
    Raises :class:`InputError` naming the motion and field when a motion does not fit.
    """
    return _document(motions, version, name, None)


def write_mmm(
    path: str | Path,
    motions: MMMMotion | Iterable[MMMMotion],
    *,
    version: Version = "2.0",
    name: str | None = None,
) -> None:
    """Write ``motions`` to an MMM XML file atomically (see :func:`mmm_to_string`).

    Raises :class:`InputError` naming ``path``, the motion and the field when a motion does not
    fit the format; nothing is written then.
    """
    path = Path(path)
    write_atomic(path, _document(motions, version, name, path).encode("utf-8"))
