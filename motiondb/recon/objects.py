"""Rigid objects: marker-layout checks and a 6-D pose per frame from the object's markers.

An object's pose maps its model frame to the lab: p_lab = R·p_object + t, with
R = Rz(yaw)·Ry(pitch)·Rx(roll) as for the MMM root. Per frame, with at least three visible
markers: a rigid (Kabsch) fit; markers further than :data:`OUTLIER_M` from it are dropped
(worst first, while three remain) — a swapped or ghost marker then does not tilt the pose;
the pose is then refined by the same bounded Levenberg–Marquardt kernel as the body IK
(:mod:`motiondb.body.chain`), warm-started from the previous frame so that the roll-pitch-yaw angles
stay continuous. Gaps up to ``max_gap_s`` between fitted frames are filled (position linear,
rotation spherical-linear) and marked ``interpolated``; longer ones stay NaN, marked ``gap``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation, Slerp

from motiondb.body.chain import Chain, lm_solve
from motiondb.body.model import ROOT_RPY
from motiondb.errors import MotionDBError
from motiondb.recon.ik import rigid_fit

OUTLIER_M = 0.02
"""A marker this far (m) from the rigid fit of the others is left out of that frame's pose."""
SYMMETRY_TOLERANCE_M = 0.005
"""Two marker layouts closer than this (m, every marker) cannot be told apart by a fit."""
MIN_SYMMETRY_ANGLE_RAD = np.radians(10.0)
STATUS = ("fitted", "interpolated", "gap")


@dataclass(frozen=True)
class ObjectFit:
    """An object's pose per frame; NaN where ``status`` is ``gap``."""

    object_id: str
    position_m: np.ndarray  # (n, 3)
    rpy_rad: np.ndarray  # (n, 3): roll, pitch, yaw
    error_m: np.ndarray  # (n,) mean distance of the used markers to the fitted model markers
    max_error_m: np.ndarray  # (n,)
    markers_used: np.ndarray  # (n,) markers in the fit (visible minus outliers)
    status: tuple[str, ...]  # per frame, one of STATUS


def layout_symmetries(local: np.ndarray, tolerance_m: float = SYMMETRY_TOLERANCE_M) -> list[float]:
    """Angles (rad) of the rotations other than the identity that map the marker layout
    ``local`` (k, 3) onto itself within ``tolerance_m``: poses a fit cannot tell apart."""
    local = np.asarray(local, dtype=float)
    base = _spread_triple(local)
    if base is None:
        return []
    reference = local[list(base)]
    distances = np.linalg.norm(local[:, None] - local[None], axis=2)
    wanted = [distances[base[0], base[1]], distances[base[0], base[2]], distances[base[1], base[2]]]
    angles: set[float] = set()
    for triple in itertools.permutations(range(len(local)), 3):
        found = [distances[triple[0], triple[1]], distances[triple[0], triple[2]],
                 distances[triple[1], triple[2]]]
        if max(abs(a - b) for a, b in zip(found, wanted, strict=True)) > 2 * tolerance_m:
            continue
        rotation, translation = rigid_fit(reference, local[list(triple)])
        moved = local @ rotation.T + translation
        nearest = np.linalg.norm(moved[:, None] - local[None], axis=2)
        match = nearest.argmin(axis=1)
        if len(set(match)) < len(local) or nearest.min(axis=1).max() > tolerance_m:
            continue
        angle = float(np.arccos(np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)))
        if angle > MIN_SYMMETRY_ANGLE_RAD:
            angles.add(round(angle, 6))
    return sorted(angles)


def _spread_triple(local: np.ndarray) -> tuple[int, int, int] | None:
    """The three markers spanning the largest triangle (None when all are collinear)."""
    best, best_area = None, 1e-9
    for i, j, k in itertools.combinations(range(len(local)), 3):
        area = np.linalg.norm(np.cross(local[j] - local[i], local[k] - local[i]))
        if area > best_area:
            best, best_area = (i, j, k), area
    return best


def layout_warning(object_id: str, local: np.ndarray) -> str | None:
    """A warning for a near-symmetric marker layout (ambiguous poses), else None."""
    angles = layout_symmetries(local)
    if not angles:
        return None
    listed = ", ".join(f"{np.degrees(a):.0f}°" for a in angles)
    return (
        f"object {object_id}: near-symmetric marker layout — rotations by {listed} map the "
        f"markers onto themselves within {SYMMETRY_TOLERANCE_M * 1000:g} mm, so its pose can "
        f"flip between equivalent fits; move one marker off the symmetry"
    )


def rigid_chain(local: np.ndarray) -> Chain:
    """The 6-DoF chain of a rigid body (x, y, z, yaw, pitch, roll) carrying ``local`` markers."""
    eye = np.tile(np.eye(3), (6, 1, 1))
    axes = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0]], float)
    return Chain(
        np.arange(-1, 5, dtype=np.int64), eye, np.zeros((6, 3)),
        np.array([0, 0, 0, 1, 1, 1], dtype=np.int64), axes,
        np.full(len(local), 5, dtype=np.int64), np.ascontiguousarray(local, dtype=float),
    )


def _inliers(local: np.ndarray, observed: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """Visible markers after dropping outliers of the rigid fit, worst first."""
    keep = visible.copy()
    while keep.sum() > 3:
        rotation, translation = rigid_fit(local[keep], observed[keep])
        distance = np.linalg.norm(local @ rotation.T + translation - observed, axis=1)
        distance[~keep] = -1.0
        worst = int(distance.argmax())
        if distance[worst] <= OUTLIER_M:
            break
        keep[worst] = False
    return keep


def fit_object(
    object_id: str, local: np.ndarray, markers: np.ndarray, rate_hz: float, max_gap_s: float
) -> ObjectFit:
    """Pose per frame of an object with markers ``local`` (k, 3; m, object frame) observed as
    ``markers`` (n, k, 3; m, NaN = missing) at ``rate_hz``."""
    n = len(markers)
    chain = rigid_chain(local)
    arrays = chain.arrays()
    columns = np.arange(6, dtype=np.int64)
    chains = chain.marker_columns(columns)
    bounds = np.full(6, np.inf)  # a free body; angles continuous over full turns
    q_all = np.full((n, 6), np.nan)
    used = np.zeros(n, dtype=np.int32)
    previous: np.ndarray | None = None
    for k in range(n):
        visible = np.isfinite(markers[k]).all(axis=1)
        if visible.sum() < 3:
            continue
        keep = _inliers(local, markers[k], visible)
        rotation, translation = rigid_fit(local[keep], markers[k, keep])
        roll, pitch, yaw = pin.rpy.matrixToRpy(rotation)
        start = np.array([*translation, yaw, pitch, roll])
        if previous is not None:  # the equivalent angles nearest the previous frame
            start[3:] = previous[3:] + np.angle(np.exp(1j * (start[3:] - previous[3:])))
        rows = np.flatnonzero(keep)
        q, _, _ = lm_solve(
            arrays, start, columns, chains, rows, np.ascontiguousarray(markers[k, rows]),
            np.ones(len(rows)), np.zeros(6), -bounds, bounds, 20, 1e-10, 1e-12, 1e-3,
        )
        q_all[k], used[k], previous = q, len(rows), q
    status = _fill_gaps(q_all, max(0, round(max_gap_s * rate_hz)))
    error = np.full(n, np.nan)
    worst = np.full(n, np.nan)
    for k in np.flatnonzero(np.isfinite(q_all[:, 0])):
        visible = np.isfinite(markers[k]).all(axis=1)
        if visible.any():
            distance = np.linalg.norm(chain.positions(q_all[k]) - markers[k], axis=1)[visible]
            error[k], worst[k] = distance.mean(), distance.max()
    return ObjectFit(
        object_id, q_all[:, :3], q_all[:, ROOT_RPY], error, worst, used, tuple(status)
    )


def _fill_gaps(q: np.ndarray, max_frames: int) -> list[str]:
    """Interpolate gaps of at most ``max_frames`` between fitted frames of q (in place)."""
    fitted = np.isfinite(q[:, 0])
    status = ["fitted" if f else "gap" for f in fitted]
    index = np.flatnonzero(fitted)
    for before, after in itertools.pairwise(index):
        missing = after - before - 1
        if missing == 0 or missing > max_frames:
            continue
        frames = np.arange(before + 1, after)
        weight = (frames - before) / (after - before)
        q[frames, :3] = q[before, :3] + weight[:, None] * (q[after, :3] - q[before, :3])
        ends = Rotation.from_euler("ZYX", q[[before, after], 3:])  # yaw, pitch, roll
        angles = Slerp([0.0, 1.0], ends)(weight).as_euler("ZYX")
        q[frames, 3:] = q[before, 3:] + np.angle(np.exp(1j * (angles - q[before, 3:])))
        for f in frames:
            status[f] = "interpolated"
    return status


def estimate_layout(markers: np.ndarray, iterations: int = 3) -> np.ndarray:
    """An object's marker positions (k, 3; m) in a frame at their centroid with axes along
    their principal directions, from a recording ``markers`` (n, k, 3; NaN = missing) of the
    markers on the rigid object: every complete frame is aligned to the current estimate
    and the aligned frames averaged."""
    complete = markers[np.isfinite(markers).all(axis=(1, 2))]
    if len(complete) == 0:
        raise MotionDBError("no frame shows all the object's markers")
    layout = complete[0] - complete[0].mean(axis=0)
    for _ in range(iterations):
        aligned = np.empty_like(complete)
        for i, frame in enumerate(complete):
            rotation, translation = rigid_fit(layout, frame)
            aligned[i] = (frame - translation) @ rotation  # Rᵀ(frame − t), row-wise
        layout = aligned.mean(axis=0)
        layout -= layout.mean(axis=0)
    _, _, vt = np.linalg.svd(layout)
    if np.linalg.det(vt) < 0:
        vt[2] *= -1.0
    return layout @ vt.T
