"""Motion analysis on the MMM model: centre of mass, whole-body angular momentum, support contacts.

Pure functions of a subject's kinematics (:class:`~motiondb.body.kinematics.Kinematics`) and its
configurations ``q`` (n, nq; NaN rows where a frame was not fitted), in the lab frame (MMM: +z
up, floor plane z = 0), SI units.

* :func:`joint_velocities` — q̇ by smoothed finite differences (Savitzky–Golay derivative) per run
  of fitted frames, root angles unwrapped first.
* :func:`dynamics` — whole-body CoM and its velocity, and the angular momentum about the CoM by
  the seed paper's eq. 1, L = Σᵢ [mᵢ (rᵢ − r_CoM) × (ṙᵢ − ṙ_CoM) + Iᵢ ωᵢ], over the model's rigid
  bodies (world-aligned axes, kg·m²/s).
* :func:`detect_contacts` — per frame and contact body (feet, hands, knees, elbows, each a few
  points on its surface), support when a point is within ``distance_m`` of the floor or of an
  environment element (its mesh's bounding box, posed per frame) *and* moves slower than
  ``speed_mps`` (a near but moving hand manipulates; it does not support).
* :func:`support_phases` — whole-body support poses (the set of supporting bodies) as phases
  with start, end and duration, and the pose each one follows (transitions).
* :func:`support_margin` — signed distance (m, positive inside) of the CoM's ground projection
  to the support polygon (convex hull of the supporting points).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.signal import savgol_filter

from motiondb.body.kinematics import Kinematics

_ROOT_ANGLES = slice(3, 6)


@dataclass(frozen=True)
class ContactBody:
    """A body part that can support the body: its segment and surface points (segment frame,
    fractions of body height)."""

    name: str
    segment: str
    points: tuple[tuple[float, float, float], ...]


def _side(sign: float, name: str, segment: str, points: Sequence[tuple[float, float, float]]):
    return ContactBody(name, segment, tuple((sign * x, y, z) for x, y, z in points))


_SOLE = -0.039  # ankle height above the sole (KIT foot_shank, fraction of height)
_FOOT = ((0.012, -0.033, _SOLE), (-0.012, -0.033, _SOLE), (0.030, 0.085, _SOLE),
         (-0.025, 0.085, _SOLE), (0.010, 0.115, _SOLE))  # heel ×2, ball ×2, toe (x: lateral)
_HAND = ((0.0, 0.0, -0.05), (0.0, 0.0, -0.108), (0.0, 0.02, -0.05))  # palm, fingertip, palmar
_KNEE = ((0.0, 0.03, 0.0),)  # front of the knee (shank frame)
_ELBOW = ((0.0, -0.02, 0.0),)  # olecranon (forearm frame)

CONTACT_BODIES: tuple[ContactBody, ...] = tuple(
    body
    for side, sign in (("l", -1.0), ("r", 1.0))
    for body in (
        _side(sign, f"{side}_foot", f"{side}_hindfoot", _FOOT),
        _side(sign, f"{side}_hand", f"{side}_hand", _HAND),
        _side(sign, f"{side}_knee", f"{side}_shank", _KNEE),
        _side(sign, f"{side}_elbow", f"{side}_forearm", _ELBOW),
    )
)
"""Contact bodies in table order: per side foot, hand, knee, elbow."""

CONTACT_ORDER = tuple(f"{s}_{part}" for part in ("foot", "hand", "knee", "elbow") for s in "lr")
"""Contact body names in the order support labels list them (feet, hands, knees, elbows)."""


@dataclass(frozen=True)
class ContactOptions:
    """Support thresholds: distance to a surface (m); speed (m/s): a point supports while it
    moves slower than ``speed_mps`` + ``speed_gain`` × the body's speed (the mean horizontal
    speed of the feet's contact points in that frame: stance feet move more the faster the
    gait); shortest run kept (s); smoothing of the speeds (s). The speed figures were tuned
    on the sample's motions; ``python -m bench contacts`` gives the tuning's out-of-sample
    rates by two-fold cross-validation."""

    distance_m: float = 0.02
    speed_mps: float = 0.1
    speed_gain: float = 0.2
    min_run_s: float = 0.03
    smoothing_s: float = 0.07


DEFAULT_OPTIONS = ContactOptions()


@dataclass(frozen=True)
class Box:
    """An environment element: its mesh's bounding box (object frame) and its pose per frame
    (rotation (n, 3, 3), translation (n, 3); NaN where not tracked)."""

    name: str
    centre: np.ndarray
    half_size: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray


@dataclass(frozen=True)
class Dynamics:
    """Whole-body CoM (n, 3) m, its velocity (n, 3) m/s and the angular momentum about it
    (n, 3) kg·m²/s, NaN where the frame or its velocity is unknown."""

    com_m: np.ndarray
    com_velocity_mps: np.ndarray
    angular_momentum: np.ndarray


@dataclass(frozen=True)
class Contacts:
    """Per contact body (in ``names`` order) and frame: support flag, distance to the nearest
    surface (m), speed of the nearest point (m/s), that surface ("floor" or an element)."""

    names: tuple[str, ...]
    in_contact: np.ndarray
    distance_m: np.ndarray
    speed_mps: np.ndarray
    surface: np.ndarray
    support_points: np.ndarray


@dataclass(frozen=True)
class Phase:
    """A run of frames with the same support pose; ``end_frame`` is the last frame."""

    support: str
    kind: str
    start_frame: int
    end_frame: int
    n_contacts: int
    previous: str | None


# --- velocities ----------------------------------------------------------------------------


def _window(rate_hz: float, smoothing_s: float, length: int) -> int:
    frames = max(3, round(smoothing_s * rate_hz) | 1)
    return min(frames, length if length % 2 else length - 1)


def finite_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, stop) of the runs of True in a boolean vector (e.g. of fitted frames)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def smoothed_derivative(
    values: np.ndarray, rate_hz: float, smoothing_s: float = 0.07
) -> np.ndarray:
    """d/dt of ``values`` (n, ...) by a quadratic Savitzky–Golay filter over ``smoothing_s``
    (at least 3 frames), separately on each run of finite rows; NaN elsewhere and on runs of
    one frame."""
    flat = values.reshape(len(values), -1)
    out = np.full(flat.shape, np.nan)
    for first, stop in finite_runs(np.isfinite(flat).all(axis=1)):
        if stop - first < 2:
            continue
        chunk = flat[first:stop]
        if stop - first < 3:
            out[first:stop] = (chunk[1] - chunk[0]) * rate_hz
            continue
        window = _window(rate_hz, smoothing_s, stop - first)
        out[first:stop] = savgol_filter(
            chunk, window, 2, deriv=1, delta=1.0 / rate_hz, axis=0, mode="interp"
        )
    return out.reshape(values.shape)


def unwrap_root(q: np.ndarray) -> np.ndarray:
    """Configurations (n, nq) with the root angles unwrapped along each run of fitted frames."""
    unwrapped = q.copy()
    for first, stop in finite_runs(np.isfinite(q).all(axis=1)):
        unwrapped[first:stop, _ROOT_ANGLES] = np.unwrap(q[first:stop, _ROOT_ANGLES], axis=0)
    return unwrapped


def joint_velocities(q: np.ndarray, rate_hz: float, smoothing_s: float = 0.07) -> np.ndarray:
    """q̇ (n, nq) by smoothed finite differences; the root angles are unwrapped first."""
    return smoothed_derivative(unwrap_root(q), rate_hz, smoothing_s)


# --- centre of mass and angular momentum ---------------------------------------------------


def body_momentum(
    kin: Kinematics, q: np.ndarray, v: np.ndarray, data: pin.Data | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CoM (m), CoM velocity (m/s) and angular momentum about the CoM (kg·m²/s) of one
    configuration ``q`` moving with ``v``: eq. 1, Σᵢ mᵢ (rᵢ − c) × (ṙᵢ − ċ) + Iᵢ ωᵢ over the
    segments, which is the angular part of the centroidal momentum (pinocchio's
    ``computeCentroidalMomentum``, one pass over the tree)."""
    data = data or kin.new_data()
    momentum = pin.computeCentroidalMomentum(kin.model, data, q, v)
    return data.com[0].copy(), momentum.linear / data.mass[0], momentum.angular.copy()


def dynamics(kin: Kinematics, q: np.ndarray, v: np.ndarray,
             data: pin.Data | None = None) -> Dynamics:
    """CoM, CoM velocity and angular momentum per frame of ``q`` with velocities ``v``; the
    CoM is given wherever ``q`` is, the velocities wherever ``v`` is too (``data``: scratch
    data of ``kin``'s model, made when not given)."""
    n = len(q)
    com, velocity, momentum = (np.full((n, 3), np.nan) for _ in range(3))
    data = data or kin.new_data()
    for k in range(n):
        if not np.isfinite(q[k]).all():
            continue
        if np.isfinite(v[k]).all():
            com[k], velocity[k], momentum[k] = body_momentum(kin, q[k], v[k], data)
        else:
            com[k] = pin.centerOfMass(kin.model, data, q[k])
    return Dynamics(com, velocity, momentum)


# --- contacts ------------------------------------------------------------------------------


def contact_points(kin: Kinematics, q: np.ndarray,
                   data: pin.Data | None = None) -> dict[str, np.ndarray]:
    """World positions (n, k, 3) of every contact body's points (NaN for unfitted frames;
    ``data``: scratch data of ``kin``'s model, made when not given)."""
    model, data = kin.model, data or kin.new_data()
    height = kin.body.height
    out = {b.name: np.full((len(q), len(b.points), 3), np.nan) for b in CONTACT_BODIES}
    local = {b.name: np.array(b.points) * height for b in CONTACT_BODIES}
    for k, row in enumerate(q):
        if not np.isfinite(row).all():
            continue
        pin.forwardKinematics(model, data, row)
        for body in CONTACT_BODIES:
            pose = pin.updateFramePlacement(model, data, kin.segment_frames[body.segment])
            out[body.name][k] = local[body.name] @ pose.rotation.T + pose.translation
    return out


def mesh_box(low: Sequence[float], high: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half size of the axis-aligned box between a mesh's vertex bounds ``low`` and
    ``high`` (object frame)."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    return (low + high) / 2.0, (high - low) / 2.0


def surface_distance(points: np.ndarray, boxes: Sequence[Box]) -> tuple[np.ndarray, np.ndarray]:
    """Distance (n, k) of points (n, k, 3) to the nearest support surface — the floor z = 0
    (below it counts as 0) or an element's box (inside counts as 0) — and that surface's name."""
    distance = np.maximum(points[..., 2], 0.0)
    surface = np.full(distance.shape, "floor", dtype=object)
    for box in boxes:
        local = np.einsum("nji,nkj->nki", box.rotation, points - box.translation[:, None, :])
        outside = np.maximum(np.abs(local - box.centre) - box.half_size, 0.0)
        d = np.linalg.norm(outside, axis=2)
        closer = d < distance  # False where the box pose is unknown (NaN)
        distance = np.where(closer, d, distance)
        surface[closer] = box.name
    return distance, surface


def _clean(flags: np.ndarray, min_frames: int) -> np.ndarray:
    """Flags with runs (of either value) shorter than ``min_frames`` flipped, shortest first
    where they touch; the first and last run are kept."""
    flags = flags.copy()
    if min_frames < 2:
        return flags
    for value in (True, False):  # drop short blips first, then fill short gaps
        for first, stop in finite_runs(flags == value):
            if stop - first < min_frames and first > 0 and stop < len(flags):
                flags[first:stop] = not value
    return flags


def detect_contacts(
    points: Mapping[str, np.ndarray],
    boxes: Sequence[Box],
    rate_hz: float,
    options: ContactOptions = DEFAULT_OPTIONS,
) -> Contacts:
    """Support contacts per body and frame from point positions (``contact_points``)."""
    names = tuple(b.name for b in CONTACT_BODIES)
    n = len(next(iter(points.values())))
    in_contact = np.zeros((len(names), n), dtype=bool)
    distance = np.full((len(names), n), np.nan)
    speed = np.full((len(names), n), np.nan)
    surface = np.full((len(names), n), None, dtype=object)
    support = []
    min_frames = round(options.min_run_s * rate_hz)
    velocity = {name: smoothed_derivative(p, rate_hz, options.smoothing_s)
                for name, p in points.items()}
    feet = np.concatenate([velocity[b.name][..., :2] for b in CONTACT_BODIES
                           if b.name.endswith("_foot")], axis=1)
    body = np.linalg.norm(feet, axis=2).mean(axis=1)  # NaN where a foot is not fitted
    threshold = options.speed_mps + options.speed_gain * body
    for b, name in enumerate(names):
        p = points[name]
        d, where = surface_distance(p, boxes)
        s = np.linalg.norm(velocity[name], axis=2)
        near = (d <= options.distance_m) & (s <= threshold[:, None])
        fitted = np.isfinite(p).all(axis=(1, 2))
        nearest = np.argmin(np.where(np.isfinite(d), d, np.inf), axis=1)
        rows = np.arange(n)
        distance[b] = np.where(fitted, d[rows, nearest], np.nan)
        speed[b] = s[rows, nearest]
        surface[b] = np.where(fitted, where[rows, nearest], None)
        in_contact[b] = _clean(near.any(axis=1), min_frames) & fitted
        support.append(np.where((near & in_contact[b][:, None])[..., None], p, np.nan))
    return Contacts(names, in_contact, distance, speed, surface, np.concatenate(support, axis=1))


# --- support poses and polygon -------------------------------------------------------------


def support_label(active: Sequence[str]) -> str:
    """Support pose label: the supporting bodies joined by "+" (feet first), "none" in flight."""
    ordered = [name for name in CONTACT_ORDER if name in active]
    return "+".join(ordered) if ordered else "none"


def support_kind(active: Sequence[str]) -> str:
    """double_support, single_support, flight, or multi_contact (hands, knees or elbows)."""
    feet = sum(name.endswith("_foot") for name in active)
    if len(active) > feet:
        return "multi_contact"
    return ("flight", "single_support", "double_support")[feet]


def support_phases(contacts: Contacts, fitted: np.ndarray) -> list[Phase]:
    """Runs of frames with the same support pose; unfitted frames form "unknown" phases."""
    labels = []
    for k in range(contacts.in_contact.shape[1]):
        active = [n for n, c in zip(contacts.names, contacts.in_contact[:, k], strict=True) if c]
        labels.append(
            (support_label(active), support_kind(active), len(active)) if fitted[k]
            else ("unknown", "unknown", 0)
        )
    phases: list[Phase] = []
    start = 0
    for k in range(1, len(labels) + 1):
        if k == len(labels) or labels[k] != labels[start]:
            support, kind, count = labels[start]
            previous = phases[-1].support if phases else None
            phases.append(Phase(support, kind, start, k - 1, count, previous))
            start = k
    return phases


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (m, 2) of 2-D points in counter-clockwise order (monotone chain)."""
    unique = sorted(set(map(tuple, np.round(points, 12).tolist())))
    if len(unique) < 3:
        return np.array(unique, dtype=float).reshape(-1, 2)

    def half(sequence: list[tuple[float, float]]) -> list[tuple[float, float]]:
        chain: list[tuple[float, float]] = []
        for p in sequence:
            while len(chain) >= 2:
                a, b = chain[-2], chain[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > 1e-15:
                    break
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(unique), half(unique[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p: tuple[float, float], a: Sequence[float], b: Sequence[float]) -> float:
    abx, aby = b[0] - a[0], b[1] - a[1]
    length = abx * abx + aby * aby
    t = 0.0 if not length else min(max(((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / length,
                                       0.0), 1.0)
    dx, dy = p[0] - (a[0] + t * abx), p[1] - (a[1] + t * aby)
    return math.sqrt(dx * dx + dy * dy)


def polygon_margin(point: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance (m) of a 2-D point to a convex polygon: positive inside, negative
    outside; a hull of one or two points has no inside; NaN for no points."""
    if len(hull) == 0:
        return float("nan")
    p = (float(point[0]), float(point[1]))
    corners = hull.tolist()
    if len(corners) == 1:
        return -_segment_distance(p, corners[0], corners[0])
    edges = list(zip(corners, corners[1:] + corners[:1], strict=True))
    nearest = min(_segment_distance(p, a, b) for a, b in edges)
    if len(corners) == 2:
        return -nearest
    inside = all(
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0 for a, b in edges
    )
    return nearest if inside else -nearest


def support_margin(com_m: np.ndarray, support_points: np.ndarray) -> np.ndarray:
    """Per frame, signed distance (m) of the CoM's ground projection to the support polygon
    (convex hull of the supporting points, NaN rows ignored); NaN without support or CoM."""
    out = np.full(len(com_m), np.nan)
    for k in range(len(com_m)):
        xy = support_points[k][np.isfinite(support_points[k]).all(axis=1), :2]
        if len(xy) and np.isfinite(com_m[k]).all():
            out[k] = polygon_margin(com_m[k, :2], convex_hull(xy))
    return out
