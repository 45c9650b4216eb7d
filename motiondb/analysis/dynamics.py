"""Inverse dynamics on the MMM model: joint torques and root residuals from the reconstructed
motion, the model's masses and inertias and the measured external forces.

Pure functions, SI units, lab frame (MMM: +z up, floor z = 0). A *wrench* is a (..., 6) array
``[fx, fy, fz, mx, my, mz]`` in N and N·m: a force and its moment about the lab origin, lab axes.

* :func:`derivatives` — q̇ and q̈ by quartic Savitzky–Golay derivatives over ``window_s``
  (default 0.15 s: 15 frames at 100 Hz, −3 dB near 11 Hz; a quadratic fit would bias q̈ of
  walking by 8–10 % at that window) on each run of fitted frames, root angles unwrapped
  first. The external forces are used as ingestion resampled them to the frames (a boxcar of
  one frame period): smoothing them with the same filter smears the load steps at foot
  strike and cost 8 % RMS of the sample's hip, knee and ankle torques (0.5–1.8 % without).
* :func:`plate_wrenches` — each force plate's wrench per frame from the ``sensor_frames`` table
  (force, moment about the plate's surface centre, centre of pressure, free moment): the
  surface centre is recovered from the loaded frames (CoP and free moment), then every frame's
  moment is carried to the lab origin, so frames whose CoP is undefined (normal force below
  the reader's threshold) keep their force. Plates are taken as level (normal +z).
* :func:`assign_plates` — the rule that applies a plate to a body: per frame, to the foot
  (hindfoot segment, which carries the foot's mass) with a sole point nearest its centre of
  pressure in 3-D (the foot standing on the plate, whether or not contact detection saw it);
  unloaded frames carry no wrench.
* :func:`sensor_wrenches` — a 3-axis force sensor (``sensor_frames``; sensor axes taken as lab
  axes, the force the subject receives) applied at the palm of the segment the sensor is named
  after when it is one, else of ``default_segment`` (a hand-held sensor).
* :func:`joint_torques` — pinocchio's RNEA, ``pin.rnea(model, data, q, v, a, fext)``, per frame:
  generalised forces (n, nv); the first six are the root's (the residual), the others the
  joint torques in N·m about each joint's axis.
* :func:`root_residuals` — the residual wrench (n, 6): force (N) and moment (N·m) about the
  pelvis origin, lab axes, that the root would need besides the measured forces.
* :func:`summarise` — AddBiomechanics' per-motion figures over the frames used: RMS residual
  force (N, % of body weight, % of the peak measured force) and RMS residual moment (N·m).

Gravity is :data:`motiondb.body.model.GRAVITY` (standard gravity, as in the OpenSim export),
which :func:`motiondb.body.kinematics.build` sets on the pinocchio model; the body weight is
reported against it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pyarrow as pa
import pyarrow.compute as pc
from scipy.signal import savgol_filter

from motiondb.analysis import mechanics
from motiondb.body.kinematics import Kinematics
from motiondb.body.model import GRAVITY

MIN_LOAD_N = 20.0
"""A plate pushing with less normal force carries no wrench, and a foot it is applied to with
less does not count as measured (the C3D writer's CoP threshold)."""
FEET = ("l_foot", "r_foot")
"""The contact bodies force plates are applied to (:data:`mechanics.CONTACT_BODIES`)."""
_PLATE = ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm", "cop_x_m", "cop_y_m", "tz_nm")
_SENSOR = ("fx_n", "fy_n", "fz_n")


@dataclass(frozen=True)
class DynamicsOptions:
    """Filter of the inverse dynamics: quartic Savitzky–Golay window (s) of q̇ and q̈."""

    window_s: float = 0.15


DEFAULT_OPTIONS = DynamicsOptions()


@dataclass(frozen=True)
class External:
    """A measured external wrench per frame (n, 6) and the segment it acts on per frame
    (n,; None where it acts on nothing)."""

    name: str
    wrench: np.ndarray
    segment: np.ndarray


@dataclass(frozen=True)
class Summary:
    """Per-motion residual figures over ``frames`` used frames (NaN without any)."""

    frames: int
    force_rms_n: float
    force_rms_pct_weight: float
    force_rms_pct_peak: float
    moment_rms_nm: float
    peak_force_n: float


_ORDER = 4
"""Polynomial order of the Savitzky–Golay fits."""


def _window(rate_hz: float, window_s: float, length: int) -> int:
    frames = max(_ORDER + 3, round(window_s * rate_hz) | 1)
    return min(frames, length if length % 2 else length - 1)


def savgol_derivative(values: np.ndarray, rate_hz: float, window_s: float,
                      deriv: int) -> np.ndarray:
    """``values`` (n, ...) differentiated ``deriv`` times (0: smoothed; 1, 2) by a quartic
    Savitzky–Golay filter over ``window_s`` (at least 7 frames), separately on each run of
    finite rows; NaN elsewhere and on runs shorter than 7 frames."""
    flat = values.reshape(len(values), -1)
    out = np.full(flat.shape, np.nan)
    for first, stop in mechanics.finite_runs(np.isfinite(flat).all(axis=1)):
        if stop - first < _ORDER + 3:
            continue
        window = _window(rate_hz, window_s, stop - first)
        out[first:stop] = savgol_filter(flat[first:stop], window, _ORDER, deriv=deriv,
                                        delta=1.0 / rate_hz, axis=0, mode="interp")
    return out.reshape(values.shape)


def derivatives(q: np.ndarray, rate_hz: float,
                options: DynamicsOptions = DEFAULT_OPTIONS) -> tuple[np.ndarray, np.ndarray]:
    """q̇ (n, nv) and q̈ (n, nv) of configurations ``q`` (n, nq; every coordinate a 1-DoF joint,
    nv = nq) by :func:`savgol_derivative`, root angles unwrapped first."""
    unwrapped = mechanics.unwrap_root(q)
    return (savgol_derivative(unwrapped, rate_hz, options.window_s, 1),
            savgol_derivative(unwrapped, rate_hz, options.window_s, 2))


def wrench_at(force: np.ndarray, point: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """Wrench (n, 6) about the lab origin of ``force`` (n, 3) applied at ``point`` (n, 3) plus a
    pure ``moment`` (n, 3)."""
    return np.concatenate([force, np.cross(point, force) + moment], axis=-1)


def shift(wrench: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The same wrenches (n, 6) with their moments about ``point`` (n, 3) instead of the
    origin."""
    return np.concatenate([wrench[..., :3], wrench[..., 3:] - np.cross(point, wrench[..., :3])],
                          axis=-1)


def _series(frames: pa.Table, source: str, quantities: Sequence[str], n: int) -> np.ndarray:
    """Values (n, len(quantities)) of one source of a ``sensor_frames`` table (NaN if absent)."""
    rows = frames.filter(pc.equal(frames["source"], source))
    out = np.full((n, len(quantities)), np.nan)
    index = {name: i for i, name in enumerate(quantities)}
    for quantity, frame, value in zip(rows["quantity"].to_pylist(), rows["frame"].to_numpy(),
                                      rows["value"].to_numpy(zero_copy_only=False), strict=True):
        if quantity in index and frame < n:
            out[frame, index[quantity]] = value
    return out


def plate_wrenches(frames: pa.Table, n: int) -> dict[str, np.ndarray]:
    """Each force plate's wrench (n, 6) per frame from a ``sensor_frames`` table.

    The moment about the surface centre c is m = (p − c) × F + τ ẑ (CoP p, free moment τ), so on
    every loaded frame F × c = m − p × F − τ ẑ: c is their least-squares solution, and the wrench
    about the origin is (F, m + c × F) on every frame. Unloaded frames (|Fz| < MIN_LOAD_N) and a
    plate never loaded carry none.
    """
    plates = sorted(set(pc.filter(frames["source"],
                                  pc.equal(frames["kind"], "force_plate")).to_pylist()))
    out = {}
    for plate in plates:
        v = _series(frames, plate, _PLATE, n)
        force, moment = v[:, :3], v[:, 3:6]
        cop = np.column_stack([v[:, 6:8], np.zeros(n)])
        free = np.zeros((n, 3))
        free[:, 2] = v[:, 8]
        loaded = np.isfinite(v).all(axis=1) & (np.abs(force[:, 2]) >= MIN_LOAD_N)
        wrench = np.zeros((n, 6))
        if loaded.any():
            skew = np.array([pin.skew(f) for f in force[loaded]]).reshape(-1, 3)
            target = (moment[loaded] - np.cross(cop[loaded], force[loaded]) - free[loaded])
            centre = np.linalg.lstsq(skew, target.reshape(-1), rcond=None)[0]
            wrench[loaded] = np.concatenate(
                [force[loaded], moment[loaded] + np.cross(centre, force[loaded])], axis=1)
        out[plate] = wrench
    return out


def centre_of_pressure(wrench: np.ndarray) -> np.ndarray:
    """Point (n, 3) on the floor z = 0 where the wrenches' horizontal moment vanishes (NaN where
    the vertical force is below MIN_LOAD_N)."""
    fz = wrench[:, 2]
    out = np.full((len(wrench), 3), np.nan)
    loaded = np.abs(fz) >= MIN_LOAD_N
    out[loaded, 0] = -wrench[loaded, 4] / fz[loaded]
    out[loaded, 1] = wrench[loaded, 3] / fz[loaded]
    out[loaded, 2] = 0.0
    return out


def assign_plates(plates: Mapping[str, np.ndarray],
                  feet: Mapping[str, np.ndarray]) -> list[External]:
    """Force plates (name → wrench (n, 6)) applied to feet: per loaded frame, to the foot (name
    → sole point positions (n, k, 3), e.g. :func:`mechanics.contact_points`) with a sole point
    nearest the plate's centre of pressure (on the floor; 3-D distance, so a swing foot passing
    over the plate loses to the foot standing on it, whether or not contact detection saw it)."""
    names = list(feet)
    out = []
    for plate, wrench in plates.items():
        cop = centre_of_pressure(wrench)
        distance = np.stack([np.nanmin(np.linalg.norm(feet[f] - cop[:, None, :], axis=2),
                                       axis=1, initial=np.inf) for f in names], axis=1)
        nearest = np.argmin(distance, axis=1)
        segment = np.array([_SEGMENTS[names[k]] for k in nearest], dtype=object)
        segment[~np.isfinite(cop[:, 0]) | ~np.isfinite(distance).any(axis=1)] = None
        out.append(External(plate, wrench, segment))
    return out


_SEGMENTS = {body.name: body.segment for body in mechanics.CONTACT_BODIES}
_PALM = {body.segment: body.points[0] for body in mechanics.CONTACT_BODIES
         if body.name.endswith("_hand")}


def sensor_wrenches(frames: pa.Table, kin: Kinematics, q: np.ndarray,
                    default_segment: str = "r_hand",
                    data: pin.Data | None = None) -> list[External]:
    """Force sensors of a ``sensor_frames`` table as wrenches (n, 6): the force (lab axes) at
    the palm of the segment named like the sensor when the model has one, else of
    ``default_segment`` (at its origin for a segment without a palm); zero where unknown."""
    sensors = sorted(set(pc.filter(frames["source"],
                                   pc.equal(frames["kind"], "force_sensor")).to_pylist()))
    n = len(q)
    data = data or kin.new_data()
    out = []
    for sensor in sensors:
        segment = sensor if sensor in kin.segment_frames else default_segment
        force = np.nan_to_num(_series(frames, sensor, _SENSOR, n))
        local = np.array(_PALM.get(segment, (0.0, 0.0, 0.0))) * kin.body.height
        point = np.zeros((n, 3))
        for k in range(n):
            if np.isfinite(q[k]).all():
                pin.forwardKinematics(kin.model, data, q[k])
                point[k] = pin.updateFramePlacement(kin.model, data,
                                                    kin.segment_frames[segment]).act(local)
        wrench = wrench_at(force, point, np.zeros((n, 3)))
        out.append(External(sensor, wrench, np.full(n, segment, dtype=object)))
    return out


def joint_torques(kin: Kinematics, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                  external: Sequence[External] = (),
                  data: pin.Data | None = None) -> np.ndarray:
    """Generalised forces (n, nv) by RNEA with the ``external`` wrenches on their segments'
    joints (``fext`` in each joint's local frame); NaN rows where q, q̇ or q̈ is not finite."""
    model = kin.model
    data = data or kin.new_data()
    joints = {name: model.frames[f].parentJoint for name, f in kin.segment_frames.items()}
    out = np.full((len(q), model.nv), np.nan)
    for k in range(len(q)):
        if not (np.isfinite(q[k]).all() and np.isfinite(v[k]).all() and np.isfinite(a[k]).all()):
            continue
        pin.forwardKinematics(model, data, q[k])
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        for ext in external:
            if ext.segment[k] is not None:
                j = joints[ext.segment[k]]
                fext[j] = fext[j] + data.oMi[j].actInv(pin.Force(ext.wrench[k]))
        out[k] = pin.rnea(model, data, q[k], v[k], a[k], fext)
    return out


def root_residuals(kin: Kinematics, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The residual wrench (n, 6) of RNEA's root generalised forces ``tau[:, :6]``: force (N)
    and moment (N·m) about the pelvis origin in lab axes.

    The root is x, y, z translations then rotations about z, y', x'' (yaw, pitch, roll), so
    ``tau[:, :3]`` is the force and ``tau[:, 3:6]`` the moment's components along the three
    rotation axes, Eᵀ m with E's columns the axes in the lab."""
    out = np.full((len(q), 6), np.nan)
    for k in range(len(q)):
        if not np.isfinite(tau[k, :6]).all():
            continue
        yaw, pitch = q[k, 3], q[k, 4]
        z = np.array([0.0, 0.0, 1.0])
        y = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
        x = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)])
        axes = np.column_stack([z, y, x])
        out[k, :3] = tau[k, :3]
        out[k, 3:] = np.linalg.solve(axes.T, tau[k, 3:6])
    return out


def summarise(residual: np.ndarray, external: Sequence[External], used: np.ndarray,
              mass_kg: float) -> Summary:
    """AddBiomechanics' figures of the residual wrenches (n, 6) over the ``used`` frames: RMS
    of the residual force's magnitude (N, % of the body weight m·g, % of the peak magnitude of
    the summed measured force over those frames) and of the residual moment's (N·m)."""
    if not used.any():
        nan = float("nan")
        return Summary(0, nan, nan, nan, nan, nan)
    force = np.sqrt(np.mean(np.sum(residual[used, :3] ** 2, axis=1)))
    moment = np.sqrt(np.mean(np.sum(residual[used, 3:] ** 2, axis=1)))
    total = sum((e.wrench[used, :3] for e in external), np.zeros((int(used.sum()), 3)))
    peak = float(np.linalg.norm(total, axis=1).max())
    return Summary(int(used.sum()), float(force), float(100.0 * force / (mass_kg * GRAVITY)),
                   float(100.0 * force / peak) if peak > 0 else float("nan"), float(moment),
                   peak)


def measured_frames(external: Sequence[External], in_contact: Mapping[str, np.ndarray],
                    fitted: np.ndarray) -> np.ndarray:
    """Frames (n,) whose external forces are all measured: the motion has force plates or
    sensors, the frame is fitted, and every contact body in contact is a foot that a plate
    loaded with at least MIN_LOAD_N is applied to (frames without contact count: flight)."""
    if not external:
        return np.zeros(len(fitted), dtype=bool)
    used = fitted.copy()
    for name, contact in in_contact.items():
        segment = _SEGMENTS[name]
        covered = np.zeros(len(fitted), dtype=bool)
        if name in FEET:
            for e in external:
                covered |= (e.segment == segment) & (e.wrench[:, 2] >= MIN_LOAD_N)
        used &= ~contact | covered
    return used
