"""Synthetic whole-body motions on the scaled MMM model, with exact ground truth.

A motion is made from a footstep plan (stance intervals with fixed foot poses), a pelvis path
and upper-body joint curves: the pelvis height follows from what the legs can reach, the legs are
solved by damped least squares so that every stance foot stays flat and still on the ground, and
the remaining joints follow smooth curves. Everything is a pure function of its arguments
(seeded where random), so the sample dataset is reproducible to the byte.

Conventions: MMM frame (+x right, +y forward, +z up), metres, radians, seconds; heading (yaw)
about +z, a subject with yaw 0 faces +y.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from motiondb.body.kinematics import Kinematics, marker_positions, segment_poses

Ground = Callable[[float, float], float]
"""Height (m) of the walkable surface at a horizontal position."""

LEG_JOINTS = {
    side: tuple(f"{side.upper()}{j}" for j in ("Hx", "Hz", "Hy", "Kx", "Ax", "Az", "Ay"))
    for side in ("l", "r")
}
_REACH = 0.985  # fraction of the hip-to-ankle length a stance leg may stretch to
_MAX_STEP_RAD = 0.05
_ARM_REACH = 0.95
_SWING_REACH = _REACH  # the same for a swinging leg (no knee flips; continuous at touchdown)


def flat(_x: float, _y: float) -> float:
    """Level floor at z = 0."""
    return 0.0


@dataclass(frozen=True)
class Stance:
    """A foot standing still: from ``t_on`` to ``t_off`` at ankle ground point and heading."""

    t_on: float
    t_off: float
    x: float
    y: float
    yaw: float
    z: float = 0.0


@dataclass(frozen=True)
class FootPlan:
    """Stance intervals of one foot in time order; the foot swings between them."""

    side: str
    stances: tuple[Stance, ...]
    lift_m: float = 0.08


@dataclass(frozen=True)
class Path2D:
    """Pelvis path sampled at the motion's frame times: position, heading, lean."""

    times: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    pitch: np.ndarray = field(default_factory=lambda: np.zeros(0))
    roll: np.ndarray = field(default_factory=lambda: np.zeros(0))


def frame_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """Sample times 0, 1/rate, ... covering ``duration_s``."""
    return np.arange(round(duration_s * rate_hz)) / rate_hz


def smoothstep(s: np.ndarray | float) -> np.ndarray:
    """C1 ramp from 0 to 1 on [0, 1] (cosine profile)."""
    s = np.clip(s, 0.0, 1.0)
    return (1.0 - np.cos(np.pi * s)) / 2.0


def smootherstep(s: np.ndarray | float) -> np.ndarray:
    """C2 ramp from 0 to 1 on [0, 1] (quintic, zero velocity and acceleration at the ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


def speed_profile(
    times: np.ndarray,
    speed: float,
    *,
    ramp_s: float = 0.8,
    start_s: float = 0.0,
    rest_s: float = 0.0,
) -> np.ndarray:
    """Speed (m/s): at rest until ``start_s``, ramping up to ``speed``, holding it, and back at
    rest ``rest_s`` before the end (time for the last steps to catch up)."""
    stop = (times[-1] if times.size else 0.0) - rest_s
    return speed * smoothstep((times - start_s) / ramp_s) * smoothstep((stop - times) / ramp_s)


def integrate_path(
    times: np.ndarray,
    speed: np.ndarray,
    yaw: np.ndarray,
    direction_rad: float = 0.0,
    start_xy: Sequence[float] = (0.0, 0.0),
) -> np.ndarray:
    """Pelvis positions from speed and heading; ``direction_rad`` is the walking direction
    relative to the heading (0 forward, π backward, +π/2 to the subject's left)."""
    heading = yaw + direction_rad
    velocity = np.stack([-np.sin(heading), np.cos(heading)], axis=1) * speed[:, None]
    dt = np.diff(times, prepend=times[0])
    return np.asarray(start_xy) + np.cumsum(velocity * dt[:, None], axis=0)


def _lateral(yaw: float, offset: float) -> np.ndarray:
    """World xy of ``offset`` metres along the body's +x (right) axis at heading ``yaw``."""
    return offset * np.array([np.cos(yaw), np.sin(yaw)])


def gait_footsteps(
    path: Path2D,
    *,
    step_frequency_hz: float,
    duty: float,
    step_width_m: float,
    ground: Ground = flat,
    lift_m: float = 0.08,
    first: str = "r",
    foot_offset_m: float = 0.0,
) -> tuple[FootPlan, FootPlan]:
    """Alternating footsteps along a pelvis path.

    Each foot lands under its hip at the middle of its stance (stance length ``duty`` of a
    stride, so duty > 0.5 gives double support, < 0.5 flight phases); the feet rest side by
    side before the first and after the last step. ``foot_offset_m`` shifts the feet forward.
    """
    times = path.times
    t0, t1 = times[0], times[-1]
    stride = 2.0 / step_frequency_hz
    stance_half = duty * stride / 2.0
    plans = []
    for side in ("l", "r"):
        sign = -1.0 if side == "l" else 1.0
        phase = 0.0 if side == first else 0.5
        swing = stride * (1.0 - duty)
        start = t0 + 0.2 + swing + stance_half + phase * stride
        centres = np.arange(start, t1 - 0.05 - stance_half - swing, stride)

        def place(t: float, sign: float = sign) -> tuple[float, float, float]:
            i = int(np.clip(np.searchsorted(times, t), 0, times.size - 1))
            yaw = float(path.yaw[i])
            forward = foot_offset_m * np.array([-np.sin(yaw), np.cos(yaw)])
            xy = path.xy[i] + _lateral(yaw, sign * step_width_m / 2.0) + forward
            return float(xy[0]), float(xy[1]), yaw

        x, y, yaw = place(t0)
        if not centres.size:
            plans.append(
                FootPlan(side, (Stance(-np.inf, np.inf, x, y, yaw, ground(x, y)),), lift_m)
            )
            continue
        stances = [Stance(-np.inf, centres[0] - stance_half - swing, x, y, yaw, ground(x, y))]
        for c in centres:
            x, y, yaw = place(c)
            stances.append(Stance(c - stance_half, c + stance_half, x, y, yaw, ground(x, y)))
        x, y, yaw = place(t1)
        stances.append(Stance(stances[-1].t_off + swing, np.inf, x, y, yaw, ground(x, y)))
        plans.append(FootPlan(side, tuple(stances), lift_m))
    return plans[0], plans[1]


def foot_targets(plan: FootPlan, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground point under the ankle (n, 3), heading (n,) and contact flag (n,) of one foot."""
    points = np.zeros((times.size, 3))
    yaw = np.zeros(times.size)
    contact = np.zeros(times.size, dtype=bool)
    stances = plan.stances
    for k, t in enumerate(times):
        i = next((i for i, s in enumerate(stances) if s.t_on <= t <= s.t_off), None)
        if i is not None:
            s = stances[i]
            points[k] = (s.x, s.y, s.z)
            yaw[k] = s.yaw
            contact[k] = True
            continue
        j = next(i for i, s in enumerate(stances) if s.t_on > t)
        a, b = stances[j - 1], stances[j]
        s = (t - a.t_off) / (b.t_on - a.t_off)
        u = float(smootherstep(s))
        arc = np.sin(np.pi * s) ** 2  # lifts off and touches down with zero vertical speed
        points[k] = (
            a.x + u * (b.x - a.x),
            a.y + u * (b.y - a.y),
            a.z + u * (b.z - a.z) + (plan.lift_m + 0.5 * abs(b.z - a.z)) * arc,
        )
        yaw[k] = a.yaw + u * np.angle(np.exp(1j * (b.yaw - a.yaw)))
    return points, yaw, contact


def _erode_then_smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Running minimum over ±``window`` samples, then two running means over ``window``
    samples: a smooth (C1) curve that stays below ``values``."""
    if window < 2:
        return values
    pad = np.pad(values, window, mode="edge")
    curve = np.array([pad[i : i + 2 * window + 1].min() for i in range(values.size)])
    kernel = np.ones(window) / window
    for _ in range(2):
        padded = np.pad(curve, (window // 2, window - 1 - window // 2), mode="edge")
        curve = np.convolve(padded, kernel, mode="valid")
    return curve


def pelvis_heights(
    kin: Kinematics,
    path: Path2D,
    feet: Mapping[str, tuple[np.ndarray, np.ndarray]],
    nominal_m: np.ndarray,
    rate_hz: float,
) -> np.ndarray:
    """Pelvis (root) height: ``nominal_m`` lowered where a stance leg could not otherwise reach
    its foot (``feet`` maps a side to ground points and contact flags)."""
    body = kin.body
    hip = {side: body.segment(f"{side}_thigh").origin for side in ("l", "r")}
    leg = body.segment("l_thigh").length + body.segment("l_shank").length
    ankle = body.height * 0.039
    limit = np.full(path.times.size, np.inf)
    for side, (points, contact) in feet.items():
        hx, hy, hz = hip[side]
        for k in np.flatnonzero(contact):
            yaw = path.yaw[k]
            hip_xy = path.xy[k] + _lateral(yaw, hx) + hy * np.array([-np.sin(yaw), np.cos(yaw)])
            horizontal = np.linalg.norm(points[k, :2] - hip_xy)
            reach = max((_REACH * leg) ** 2 - horizontal**2, 0.0) ** 0.5
            limit[k] = min(limit[k], points[k, 2] + ankle + reach - hz)
    return _erode_then_smooth(np.minimum(nominal_m, limit), int(0.2 * rate_hz))


class _Solver:
    """Damped least-squares position/orientation solver on selected joints."""

    def __init__(self, kin: Kinematics) -> None:
        self.kin = kin
        self.data = kin.new_data()
        self.index = {n: i for i, n in enumerate(kin.coordinate_names)}

    def position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position of segment ``frame`` at ``q``."""
        pin.forwardKinematics(self.kin.model, self.data, q)
        frame_id = self.kin.segment_frames[frame]
        return pin.updateFramePlacement(self.kin.model, self.data, frame_id).translation.copy()

    def solve(
        self,
        q: np.ndarray,
        frame: str,
        joints: Sequence[str],
        position: np.ndarray,
        rotation: np.ndarray | None = None,
        iterations: int = 40,
        damping: float = 1e-3,
    ) -> np.ndarray:
        """q with ``joints`` moved so that segment ``frame`` reaches the target pose."""
        model = self.kin.model
        frame_id = self.kin.segment_frames[frame]
        columns = [self.index[j] for j in joints]
        q = q.copy()
        for _ in range(iterations):
            pin.forwardKinematics(model, self.data, q)
            pose = pin.updateFramePlacement(model, self.data, frame_id)
            error = position - pose.translation
            rows = slice(0, 3)
            if rotation is not None:
                error = np.concatenate([error, pin.log3(rotation @ pose.rotation.T)])
                rows = slice(0, 6)
            if np.abs(error).max() < 1e-7:
                break
            jac = pin.computeFrameJacobian(
                model, self.data, q, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
            j = jac[rows][:, columns]
            step = j.T @ np.linalg.solve(j @ j.T + damping**2 * np.eye(j.shape[0]), error)
            largest = np.abs(step).max()
            if largest > _MAX_STEP_RAD:  # small steps: stay on the branch of the previous frame
                step *= _MAX_STEP_RAD / largest
            q[columns] += step
            q[columns] = np.clip(q[columns], self.kin.lower[columns], self.kin.upper[columns])
        return q


@dataclass(frozen=True)
class Synthesis:
    """A synthesised motion: configurations (n, nq), foot contacts, and its time axis."""

    times: np.ndarray
    q: np.ndarray
    contacts: dict[str, np.ndarray]


def synthesise(
    kin: Kinematics,
    path: Path2D,
    feet: Sequence[FootPlan],
    joints: Mapping[str, np.ndarray],
    *,
    rate_hz: float,
    crouch_m: float = 0.01,
    hand_targets: Mapping[str, np.ndarray] | None = None,
) -> Synthesis:
    """Whole-body configurations for a pelvis path, foot plans and joint curves.

    ``joints`` maps joint names to angle curves (rad, one value per frame); legs are solved so
    that stance feet stay flat and still; ``hand_targets`` maps ``l``/``r`` to wrist-segment
    (hand) positions (n, 3) that the arm joints reach.
    """
    body = kin.body
    times = path.times
    targets = {p.side: foot_targets(p, times) for p in feet}
    nominal = np.full(times.size, body.floor_to_root * body.height - crouch_m)
    ground_under = np.mean([t[0][:, 2] for t in targets.values()], axis=0)
    heights = pelvis_heights(
        kin, path, {s: (t[0], t[2]) for s, t in targets.items()}, nominal + ground_under, rate_hz
    )
    solver = _Solver(kin)
    index = solver.index
    ankle = body.height * 0.039
    leg = body.segment("l_thigh").length + body.segment("l_shank").length
    pitch = path.pitch if path.pitch.size else np.zeros(times.size)
    roll = path.roll if path.roll.size else np.zeros(times.size)
    configurations = np.zeros((times.size, kin.nq))
    reached = {side: np.zeros(times.size, dtype=bool) for side in targets}
    q = kin.neutral()
    for side in ("l", "r"):  # start from bent knees: a straight knee is a singular pose
        q[index[f"{side.upper()}Kx"]] = -0.3
        q[index[f"{side.upper()}Hx"]] = 0.15
        q[index[f"{side.upper()}Ax"]] = 0.15
    for k in range(times.size):
        q[:2] = path.xy[k]
        q[2] = heights[k]
        q[3:6] = (path.yaw[k], pitch[k], roll[k])
        for name, curve in joints.items():
            q[index[name]] = curve[k]
        q[6:] = np.clip(q[6:], kin.lower[6:], kin.upper[6:])
        for side, (points, yaw, contact) in targets.items():
            rotation = pin.rpy.rpyToMatrix(0.0, 0.0, yaw[k])
            target = points[k] + np.array([0.0, 0.0, ankle])
            if not contact[k]:  # keep a swinging foot within reach: the knee stays bent
                hip = solver.position(q, f"{side}_thigh")
                distance = np.linalg.norm(target - hip)
                if distance > _SWING_REACH * leg:
                    target = hip + (target - hip) * (_SWING_REACH * leg / distance)
            q = solver.solve(q, f"{side}_hindfoot", LEG_JOINTS[side], target, rotation)
            error = np.linalg.norm(solver.position(q, f"{side}_hindfoot") - target)
            reached[side][k] = error < 1e-3
        for side, positions in (hand_targets or {}).items():
            arm = [f"{side.upper()}{j}" for j in ("Sx", "Sz", "Sy", "Ex", "Ez")]
            shoulder = solver.position(q, f"{side}_upper_arm")
            reach = _ARM_REACH * (body.segment(f"{side}_upper_arm").length
                                  + body.segment(f"{side}_forearm").length)
            target = positions[k]
            distance = np.linalg.norm(target - shoulder)
            if distance > reach:  # keep the elbow bent: a straight elbow is singular
                target = shoulder + (target - shoulder) * (reach / distance)
            q = solver.solve(q, f"{side}_hand", arm, target, iterations=30, damping=1e-2)
        configurations[k] = q
    # True contact: a planned stance whose foot the legs could actually hold in place.
    return Synthesis(times, configurations, {s: t[2] & reached[s] for s, t in targets.items()})


def gait_joint_curves(
    times: np.ndarray,
    step_frequency_hz: float,
    *,
    amplitude: float = 1.0,
    running: bool = False,
    phase_rad: float = 0.0,
) -> dict[str, np.ndarray]:
    """Arm swing, elbow, trunk and head curves that accompany a gait (legs are solved)."""
    stride = step_frequency_hz / 2.0
    phase = 2 * np.pi * stride * times + phase_rad
    swing = amplitude * (0.35 if running else 0.25)
    elbow = 1.2 if running else 0.25
    return {
        "LSx": swing * np.sin(phase),  # left arm forward while the right leg is forward
        "RSx": -swing * np.sin(phase),
        "LSy": np.full(times.size, 0.12),
        "RSy": np.full(times.size, -0.12),
        "LEx": elbow + 0.1 * amplitude * np.sin(phase),
        "REx": elbow - 0.1 * amplitude * np.sin(phase),
        "BTz": 0.06 * amplitude * np.sin(phase),
        "BPx": np.full(times.size, -0.08 if running else -0.02),
        "BUNx": np.full(times.size, 0.05 if running else 0.0),
    }


def sway(times: np.ndarray, seed: int, amplitude: float) -> np.ndarray:
    """Smooth random sway (sum of a few low-frequency sines), zero mean."""
    rng = np.random.default_rng(seed)
    curve = np.zeros(times.size)
    for _ in range(4):
        frequency = rng.uniform(0.1, 0.6)
        curve += np.sin(2 * np.pi * frequency * times + rng.uniform(0, 2 * np.pi))
    return amplitude * curve / 4.0


def markers_of(kin: Kinematics, q: np.ndarray) -> np.ndarray:
    """Virtual marker trajectories (n, n_markers, 3) in metres for configurations q."""
    data = kin.new_data()
    return np.stack([marker_positions(kin, row, data) for row in q])


def segment_trajectory(kin: Kinematics, q: np.ndarray, segment: str) -> list[pin.SE3]:
    """World pose of one segment frame per configuration."""
    data = kin.new_data()
    return [segment_poses(kin, row, data)[segment] for row in q]
