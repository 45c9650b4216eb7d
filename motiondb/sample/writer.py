"""The bundled synthetic sample dataset: a raw dataset folder with known ground truth.

:func:`write_sample` writes, deterministically (same bytes on every run), a raw dataset in the
layout of :mod:`motiondb.raw.folder`: three subjects of different size, object models with meshes,
and motions covering walking at several speeds and directions, running, turning, stairs, a beam,
push recovery with a hand-held force sensor and a chest IMU, manipulation of tracked objects,
two subjects in one capture and a recording with marker gaps and noise. Each motion is made by
moving the scaled MMM model (:mod:`motiondb.sample.synthetic`), writing its virtual markers to C3D
and rendering a synchronised video. The true joint angles, foot contacts and object poses are kept
beside the raw data in ``ground_truth/`` for tests and benchmarks (not part of the dataset); the
walk over force plates is balanced so that its plates measure what it needs
(:mod:`motiondb.sample.dynamics`), and its true joint torques and root residuals are kept too.

:func:`write_scale_sample` writes N short walking motions for scale tests.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from motiondb.analysis.dynamics import root_residuals
from motiondb.body.kinematics import Kinematics, build, segment_poses
from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.files import write_atomic
from motiondb.formats.c3d_writer import AnalogChannel, ForcePlate, write_c3d
from motiondb.media.video import PointGroup, render_stick_figure
from motiondb.recon.calibration import calibrated_model, scale_groups
from motiondb.sample import dynamics as sd
from motiondb.sample import synthetic as sy

RATE_HZ = 100.0
ANALOG_RATE_HZ = 1000.0
VIDEO_FPS = 25.0
GRAVITY = 9.80665
MARKER_NOISE_M = 0.0005
SEED = 20161013
PLATE_HALF_SIZE_M = (0.30, 0.45)
"""Half width (x) and length (y) of the sample's force plates (0.6 × 0.9 m, a common size)."""

SUBJECTS = {
    "s01": {
        "sex": "female",
        "age": 24,
        "height": 1.62,
        "mass": 55.0,
        "private": {"name": "Alice Example", "email": "alice@example.org"},
    },
    "s02": {
        "sex": "male",
        "age": 31,
        "height": 1.78,
        "mass": 76.0,
        "private": {"name": "Bob Example", "email": "bob@example.org"},
    },
    "s03": {
        "sex": "male",
        "age": 45,
        "height": 1.91,
        "mass": 92.0,
        "private": {"name": "Carol Example", "email": "carol@example.org"},
    },
}

# Anthropometric measurements (KIT database) as (fraction of body height) of the MMM model.
_ANTHROPOMETRY = {
    "total_leg": 0.530,
    "thigh": 0.245,
    "shank": 0.246,
    "foot_shank": 0.039,
    "foot": 0.152,
    "pelvis": 0.040,
    "pelvis_width": 0.104,
    "trunk": 0.310,
    "abdomen": 0.060,
    "thorax": 0.210,
    "thorax_abdomen": 0.270,
    "head_neck": 0.160,
    "shoulder": 0.220,
    "shoulder_offset": 0.023,
    "upper_arm": 0.188,
    "forearm": 0.145,
    "forearm_hand": 0.253,
    "total_arm": 0.441,
    "hand": 0.108,
    "hand_length": 0.108,
    "hand_width": 0.058,
    "wrist_width": 0.032,
    "elbow_width": 0.040,
    "knee_width": 0.058,
    "ankle_width": 0.040,
}


@dataclass(frozen=True)
class ObjectModel:
    """A rigid object: markers in its frame (m), a box or cylinder mesh, its kind."""

    label: str
    kind: str
    markers: dict[str, tuple[float, float, float]]
    shape: tuple[str, tuple[float, ...]]
    mass_kg: float | None = None
    description: str = ""


OBJECTS = {
    "cup": ObjectModel(
        "cup",
        "manipulated",
        {
            "cup1": (0.04, 0.0, 0.10),
            "cup2": (-0.02, 0.035, 0.10),
            "cup3": (-0.02, -0.035, 0.08),
            "cup4": (0.0, 0.04, 0.02),
        },
        ("cylinder", (0.04, 0.10)),
        0.25,
        "ceramic cup",
    ),
    "bowl": ObjectModel(
        "bowl",
        "manipulated",
        {
            "bowl1": (0.10, 0.0, 0.07),
            "bowl2": (-0.05, 0.087, 0.07),
            "bowl3": (-0.05, -0.087, 0.07),
            "bowl4": (0.07, 0.07, 0.03),
        },
        ("cylinder", (0.10, 0.07)),
        0.4,
        "mixing bowl",
    ),
    "whisk": ObjectModel(
        "whisk",
        "manipulated",
        {"whisk1": (0.0, 0.0, 0.0), "whisk2": (0.015, 0.0, -0.12), "whisk3": (-0.01, 0.02, -0.20)},
        ("cylinder", (0.02, 0.25)),
        0.1,
        "kitchen whisk; frame at the handle end",
    ),
    "table": ObjectModel(
        "table",
        "environment",
        {
            "table1": (-0.4, -0.3, 0.75),
            "table2": (0.4, -0.3, 0.75),
            "table3": (0.4, 0.3, 0.75),
            "table4": (-0.25, 0.3, 0.75),
        },
        ("box", (0.8, 0.6, 0.75)),
        None,
        "kitchen table, top 0.75 m",
    ),
    "stairs": ObjectModel(
        "stairs",
        "environment",
        {
            "stairs1": (-0.5, 0.0, 0.15),
            "stairs2": (0.5, 0.0, 0.15),
            "stairs3": (-0.5, 0.9, 0.60),
            "stairs4": (0.5, 0.9, 0.60),
            "stairs5": (0.3, 0.3, 0.30),
        },
        ("steps", (1.0, 0.3, 0.15, 4, 1.1)),
        None,
        "four steps of 0.15 m rise, 0.3 m run, a block each",
    ),
    "beam": ObjectModel(
        "beam",
        "environment",
        {
            "beam1": (-0.05, 0.0, 0.10),
            "beam2": (0.05, 0.0, 0.10),
            "beam3": (-0.05, 3.0, 0.10),
            "beam4": (0.05, 2.0, 0.10),
        },
        ("box", (0.10, 3.0, 0.10)),
        None,
        "balance beam, 0.1 m wide and high",
    ),
}


@dataclass(frozen=True)
class Placement:
    """An object's pose per frame (rotation (n, 3, 3), translation (n, 3), m)."""

    rotation: np.ndarray
    translation: np.ndarray

    def markers(self, model: ObjectModel) -> np.ndarray:
        """World marker trajectories (n, n_markers, 3)."""
        local = np.array(list(model.markers.values()))
        return np.einsum("nij,mj->nmi", self.rotation, local) + self.translation[:, None, :]


def static_placement(n: int, translation: Sequence[float], yaw: float = 0.0) -> Placement:
    """An object standing still."""
    rotation = pin.rpy.rpyToMatrix(0.0, 0.0, yaw)
    return Placement(np.repeat(rotation[None], n, 0), np.repeat(np.array([translation]), n, 0))


@dataclass
class SubjectTake:
    """One subject's part of a motion: id, configurations, contacts, C3D prefix."""

    subject: str
    kin: Kinematics
    synthesis: sy.Synthesis
    prefix: str
    motion: sd.Motion | None = None
    """The exact q, q̇, q̈ of a balanced take (:func:`_gait`), whose ground reactions are known."""


@dataclass
class Take:
    """Everything a motion's files are made from."""

    motion_id: str
    subjects: list[SubjectTake]
    objects: dict[str, Placement] = field(default_factory=dict)
    analogs: list[AnalogChannel] = field(default_factory=list)
    force_plates: list[ForcePlate] = field(default_factory=list)
    marker_noise_m: float = MARKER_NOISE_M
    gaps: Sequence[tuple[str, float, float]] = ()
    meta: dict = field(default_factory=dict)


def subject_kinematics(subject: str, marker_set: str = "kit",
                       perturbation: Mapping[str, Mapping] | None = None) -> Kinematics:
    """Kinematics of a sample subject's scaled model with its marker set; with a
    ``perturbation`` (:data:`PERTURBATION`'s form), the model whose segments of each scale group
    are that much longer and whose markers sit that far from their places (m, segment frame):
    the subject as it really is, which only a calibration can find."""
    spec = SUBJECTS[subject]
    body = scale(load_model(), spec["height"], spec["mass"])
    markers = load_marker_sets()[marker_set]
    if perturbation is not None:
        factors = perturbation["scale_factors"]
        segments = {segment: factors[group] for group, members in scale_groups(body).items()
                    if group in factors for segment in members}
        body, markers = calibrated_model(body, markers, segments,
                                         perturbation["offset_changes_m"])
    return build(body, markers)


SAMPLE_DATE = "2026-11-02"
"""The date of every sample motion, so their session (motion.yaml has no session)."""
STATIC_SESSION = "day-2"
"""The calibration sample's second session, calibrated on a static trial."""
PERTURBATION: dict[str, dict] = {
    "scale_factors": {"trunk": 1.03, "upper_arm": 1.04, "forearm": 0.95, "thigh": 1.05,
                      "shank": 0.96},
    "offset_changes_m": {"LKNE": (0.0, 0.012, 0.0), "RKNE": (0.0, -0.010, 0.006),
                         "LASI": (0.010, 0.0, 0.0), "RANK": (0.0, 0.0, 0.008),
                         "LWTS": (0.008, 0.0, 0.0), "RFHD": (0.0, 0.010, 0.0),
                         "C7": (-0.008, 0.0, 0.0), "RMT5": (0.0, -0.008, 0.0)},
}
"""The calibration sample's subject as it really is (:func:`write_calibration_sample`): scale
factors by scale group (motiondb.recon.calibration.scale_groups) and marker offset changes
(m, in the marker's segment frame)."""


def _path(
    times: np.ndarray,
    speed: float,
    *,
    yaw0: float = 0.0,
    turn: np.ndarray | None = None,
    direction: float = 0.0,
    start: Sequence[float] = (0.0, 0.0),
    lean: float = 0.0,
    step_frequency: float = 1.8,
) -> sy.Path2D:
    yaw = yaw0 + (turn if turn is not None else np.zeros(times.size))
    stride = 2.0 / step_frequency
    profile = sy.speed_profile(times, speed, start_s=0.2, rest_s=stride)
    xy = sy.integrate_path(times, profile, yaw, direction, start)
    phase = 2 * np.pi * step_frequency / 2 * times
    return sy.Path2D(
        times, xy, yaw + 0.04 * np.sin(phase), np.full(times.size, lean), 0.03 * np.sin(phase)
    )


def _gait(
    subject: str,
    times: np.ndarray,
    speed: float,
    *,
    step_frequency: float,
    duty: float,
    prefix: str = "",
    lift: float = 0.08,
    running: bool = False,
    ground: sy.Ground = sy.flat,
    step_width: float = 0.16,
    perturbation: Mapping[str, Mapping] | None = None,
    balanced: bool = False,
    **path_options: object,
) -> SubjectTake:
    """A walk or run; ``balanced``: smoothed and balanced so that ground reactions can explain
    it (:func:`motiondb.sample.dynamics.balanced`), with its exact q̇ and q̈; ``perturbation``:
    the subject's real body and marker placement (:func:`subject_kinematics`)."""
    kin = subject_kinematics(subject, perturbation=perturbation)
    path = _path(times, speed, step_frequency=step_frequency, **path_options)
    feet = sy.gait_footsteps(
        path,
        step_frequency_hz=step_frequency,
        duty=duty,
        step_width_m=step_width * kin.body.height / 1.75,
        ground=ground,
        lift_m=lift,
    )
    curves = sy.gait_joint_curves(
        times, step_frequency, running=running, amplitude=min(1.5, 0.5 + speed / 1.5)
    )
    crouch = 0.06 if running else 0.01
    if not balanced:
        return SubjectTake(subject, kin, sy.synthesise(kin, path, feet, curves, rate_hz=RATE_HZ,
                                                       crouch_m=crouch), prefix)

    def make(xy: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        syn = sy.synthesise(kin, replace(path, xy=xy), feet, curves, rate_hz=RATE_HZ,
                            crouch_m=crouch)
        return syn.q, syn.contacts

    def planned(q: np.ndarray, side: str) -> np.ndarray:
        return _foot_cop(kin, q, np.ones(len(q), dtype=bool), side)

    motion, planned_contacts = sd.balanced(kin, make, path.xy, planned, RATE_HZ)
    contacts = {s: c & _still(kin, motion.q, s) for s, c in planned_contacts.items()}
    return SubjectTake(subject, kin, sy.Synthesis(times, motion.q, contacts), prefix, motion)


def _still(kin: Kinematics, q: np.ndarray, side: str, speed_mps: float = 0.1) -> np.ndarray:
    """Frames (n,) whose foot moves slower than ``speed_mps`` to and from its neighbours (a
    smoothed motion's feet still move as they touch down and lift off)."""
    feet = np.array([p.translation for p in sy.segment_trajectory(kin, q, f"{side}_hindfoot")])
    step = np.linalg.norm(np.diff(feet, axis=0), axis=1) * RATE_HZ < speed_mps
    return np.concatenate([[step[0]], step]) & np.concatenate([step, [step[-1]]])


def _events(take: SubjectTake) -> list[tuple[str, str, float]]:
    """Foot strike / foot off events from the true contacts."""
    events = []
    for side, contact in take.synthesis.contacts.items():
        context = "Left" if side == "l" else "Right"
        change = np.flatnonzero(np.diff(contact.astype(int)))
        for k in change:
            label = "Foot Strike" if contact[k + 1] else "Foot Off"
            events.append((label, context, float(take.synthesis.times[k + 1])))
    return sorted(events, key=lambda e: (e[2], e[1], e[0]))


def _upsample(values: np.ndarray, times: np.ndarray, analog_times: np.ndarray) -> np.ndarray:
    if values.ndim == 1:
        return np.interp(analog_times, times, values)
    return np.stack([np.interp(analog_times, times, v) for v in values.T], axis=1)


def _second_derivative(values: np.ndarray, rate: float) -> np.ndarray:
    return np.gradient(np.gradient(values, axis=0), axis=0) * rate**2


def _shares(contact: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each foot's share (n,) of the ground reaction: a foot alone in contact carries
    everything; in double support the load passes linearly from the trailing to the leading
    foot; nothing in flight."""
    share = {s: c.astype(float) for s, c in contact.items()}
    both = contact["l"] & contact["r"]
    for first, last in _runs(both):
        leading = "l" if contact["l"][first - 1] == 0 else "r" if first > 0 else "l"
        ramp = np.linspace(0.0, 1.0, last - first + 3)[1:-1]
        share[leading][first : last + 1] = ramp
        share["r" if leading == "l" else "l"][first : last + 1] = 1.0 - ramp
    return share


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True))


def _foot_cop(kin: Kinematics, q: np.ndarray, contact: np.ndarray, side: str) -> np.ndarray:
    """Planned centre of pressure under a foot, on the floor: rolls from heel to forefoot
    during each stance."""
    poses = sy.segment_trajectory(kin, q, f"{side}_hindfoot")
    progress = np.zeros(contact.size)
    for first, last in _runs(contact):
        progress[first : last + 1] = np.linspace(0.0, 1.0, last - first + 1)
    h = kin.body.height
    cop = np.array(
        [
            p.act(np.array([0.0, (-0.02 + 0.10 * u) * h, -0.039 * h]))
            for p, u in zip(poses, progress, strict=True)
        ]
    )
    cop[:, 2] = 0.0
    return cop


def foot_loads(take: SubjectTake) -> dict[str, sd.FootLoad]:
    """Each foot's ground reaction, physically consistent with the take's smoothed motion
    (:func:`motiondb.sample.dynamics.split` of the wrench RNEA says it needs)."""
    if take.motion is None:
        raise ValueError(f"subject {take.subject}: a take without its exact motion has no loads")
    contact = take.synthesis.contacts
    cops = {s: _foot_cop(take.kin, take.synthesis.q, contact[s], s) for s in contact}
    return sd.split(sd.needed_wrench(take.kin, take.motion), contact, _shares(contact), cops)


def force_plates_under(take: SubjectTake, stances: Sequence[tuple[str, int]]) -> list[ForcePlate]:
    """Force plates (0.6 × 0.9 m) under given stances (side, stance index), each measuring its
    foot's load (:func:`foot_loads`) during that stance."""
    loads = foot_loads(take)
    times = take.synthesis.times
    analog_times = np.arange(round(times.size * ANALOG_RATE_HZ / RATE_HZ)) / ANALOG_RATE_HZ
    plates = []
    for side, index in stances:
        first, last = _runs(take.synthesis.contacts[side])[index]
        load = loads[side]
        on_plate = np.zeros(times.size)
        on_plate[first : last + 1] = 1.0
        centre = load.cop_m[first : last + 1].mean(axis=0)
        half = np.array([PLATE_HALF_SIZE_M[0], PLATE_HALF_SIZE_M[1], 0.0])
        # Corner order of Vicon / AMTI set-ups: plate z points down into the floor.
        corners = centre + np.array([[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]]) * half
        plates.append(
            ForcePlate(
                corners=corners,
                origin=np.array([0.0, 0.0, -0.04]),
                force_n=_upsample(load.force_n * on_plate[:, None], times, analog_times),
                cop_m=_upsample(load.cop_m, times, analog_times),
                tz_nm=_upsample(load.tz_nm * on_plate, times, analog_times),
            )
        )
    return plates


def chest_imu(take: SubjectTake) -> list[AnalogChannel]:
    """Accelerometer (specific force, m/s²) and gyroscope (rad/s) on the sternum, sensor axes
    = thorax segment axes, sampled at the analog rate."""
    h = take.kin.body.height
    poses = sy.segment_trajectory(take.kin, take.synthesis.q, "thorax")
    mount = np.array([0.0, 0.07 * h, 0.13 * h])
    position = np.array([p.act(mount) for p in poses])
    acceleration = _second_derivative(position, RATE_HZ) + np.array([0.0, 0.0, GRAVITY])
    rotations = np.array([p.rotation for p in poses])
    specific = np.einsum("nji,nj->ni", rotations, acceleration)
    omega = np.zeros((len(poses), 3))
    for k in range(len(poses) - 1):
        omega[k] = pin.log3(rotations[k].T @ rotations[k + 1]) * RATE_HZ
    omega[-1] = omega[-2]
    times = take.synthesis.times
    analog_times = np.arange(round(times.size * ANALOG_RATE_HZ / RATE_HZ)) / ANALOG_RATE_HZ
    channels = []
    for axis, name in enumerate("XYZ"):
        channels.append(
            AnalogChannel(
                f"IMU.Acc{name}", "m/s^2", np.interp(analog_times, times, specific[:, axis])
            )
        )
    for axis, name in enumerate("XYZ"):
        channels.append(
            AnalogChannel(f"IMU.Gyr{name}", "rad/s", np.interp(analog_times, times, omega[:, axis]))
        )
    return channels


def _hold(kin: Kinematics, q: np.ndarray, grasp: pin.SE3, side: str = "r") -> Placement:
    """Placement of an object held rigidly in a hand (``grasp`` = hand → object)."""
    poses = [p * grasp for p in sy.segment_trajectory(kin, q, f"{side}_hand")]
    rotations = np.array([p.rotation for p in poses])
    return Placement(rotations, np.array([p.translation for p in poses]))


# --- The motions ----------------------------------------------------------------------------


def _walk(motion_id: str, subject: str, speed: float, seconds: float, **options: object) -> Take:
    times = sy.frame_times(seconds, RATE_HZ)
    frequency = float(options.pop("step_frequency", 1.4 + 0.35 * speed))
    return Take(
        motion_id, [_gait(subject, times, speed, step_frequency=frequency, duty=0.62, **options)]
    )


def _walk_medium_with_plates() -> Take:
    take = _walk("walk_medium_forceplates", "s02", 1.2, 5.0, balanced=True)
    take.force_plates = force_plates_under(take.subjects[0], [("r", 2), ("l", 2)])
    return take


def _run() -> Take:
    times = sy.frame_times(4.0, RATE_HZ)
    return Take(
        "run_forward",
        [
            _gait(
                "s03", times, 3.0, step_frequency=2.8, duty=0.36, lift=0.16, running=True, lean=0.12
            )
        ],
    )


def _turn() -> Take:
    times = sy.frame_times(6.0, RATE_HZ)
    turn = (np.pi / 2) * sy.smoothstep((times - 1.8) / 2.4)
    return Take(
        "walk_turn_left", [_gait("s01", times, 0.9, step_frequency=1.7, duty=0.62, turn=turn)]
    )


def _stairs_ground(x: float, y: float) -> float:
    if abs(x) > 0.5 or y < 1.0:
        return 0.0
    return 0.15 * min(4, int((y - 1.0) / 0.3) + 1)


def _stairs() -> Take:
    times = sy.frame_times(6.0, RATE_HZ)
    take = Take(
        "stairs_up",
        [_gait("s02", times, 0.6, step_frequency=1.5, duty=0.64, lift=0.2, ground=_stairs_ground)],
    )
    take.objects["stairs"] = static_placement(times.size, (0.0, 1.0, 0.0))
    return take


def _beam_ground(x: float, y: float) -> float:
    return 0.10 if abs(x) <= 0.10 and 0.5 <= y <= 3.5 else 0.0


def _beam() -> Take:
    times = sy.frame_times(6.0, RATE_HZ)
    take = Take(
        "beam_walk",
        [
            _gait(
                "s03",
                times,
                0.45,
                step_frequency=1.4,
                duty=0.66,
                lift=0.12,
                ground=_beam_ground,
                step_width=0.0,
                start=(0.0, 0.1),
            )
        ],
    )
    take.objects["beam"] = static_placement(times.size, (0.0, 0.5, 0.0))
    return take


def _push_recovery() -> Take:
    kin = subject_kinematics("s01")
    times = sy.frame_times(4.0, RATE_HZ)
    w = 0.09
    step = 0.32
    y = step * sy.smoothstep((times - 1.0) / 1.3)
    path = sy.Path2D(
        times,
        np.stack([np.zeros(times.size), y], 1),
        np.zeros(times.size),
        -0.15 * np.exp(-(((times - 1.35) / 0.25) ** 2)),
        np.zeros(times.size),
    )
    left = sy.FootPlan(
        "l", (sy.Stance(-np.inf, 1.75, -w, 0.0, 0.0), sy.Stance(2.15, np.inf, -w, step, 0.0))
    )
    right = sy.FootPlan(
        "r", (sy.Stance(-np.inf, 1.2, w, 0.0, 0.0), sy.Stance(1.55, np.inf, w, step, 0.0))
    )
    bump = np.exp(-(((times - 1.4) / 0.2) ** 2))
    curves = {
        "LSx": 0.7 * bump,
        "RSx": 0.7 * bump,
        "LSy": 0.12 + 0.4 * bump,
        "RSy": -0.12 - 0.4 * bump,
        "LEx": np.full(times.size, 0.3),
        "REx": np.full(times.size, 0.3),
        "BPx": -0.25 * bump,
        "BUNx": 0.1 * bump + sy.sway(times, 3, 0.02),
    }
    syn = sy.synthesise(kin, path, [left, right], curves, rate_hz=RATE_HZ)
    subject = SubjectTake("s01", kin, syn, "")
    analog_times = np.arange(round(times.size * ANALOG_RATE_HZ / RATE_HZ)) / ANALOG_RATE_HZ
    push = 120.0 * np.exp(-(((analog_times - 1.05) / 0.08) ** 2))
    push[analog_times < 0.8] = 0.0
    take = Take("push_recovery", [subject])
    take.analogs = [
        AnalogChannel("Push.Fx", "N", np.zeros(analog_times.size)),
        AnalogChannel("Push.Fy", "N", push),
        AnalogChannel("Push.Fz", "N", np.zeros(analog_times.size)),
        *chest_imu(subject),
    ]
    return take


def _standing_with_hands(
    motion_id: str,
    subject: str,
    seconds: float,
    hands: Callable[[np.ndarray, Kinematics], dict[str, np.ndarray]],
    curves: dict[str, Callable[[np.ndarray], np.ndarray]],
    perturbation: Mapping[str, Mapping] | None = None,
) -> Take:
    kin = subject_kinematics(subject, perturbation=perturbation)
    times = sy.frame_times(seconds, RATE_HZ)
    w = 0.09 * kin.body.height / 1.75
    path = sy.Path2D(
        times,
        np.zeros((times.size, 2)),
        np.zeros(times.size),
        np.full(times.size, 0.05),
        np.zeros(times.size),
    )
    feet = [
        sy.FootPlan(s, (sy.Stance(-np.inf, np.inf, x, 0.0, 0.0),)) for s, x in (("l", -w), ("r", w))
    ]
    joint_curves = {name: f(times) for name, f in curves.items()}
    syn = sy.synthesise(
        kin, path, feet, joint_curves, rate_hz=RATE_HZ, hand_targets=hands(times, kin)
    )
    return Take(motion_id, [SubjectTake(subject, kin, syn, "")])


def _rest_hand(kin: Kinematics, side: str) -> np.ndarray:
    poses = sy.segment_trajectory(kin, np.array([kin.neutral()]), f"{side}_hand")
    return poses[0].translation + np.array([0.0, 0.10, 0.12])  # elbow bent: no singularity


def _pour() -> Take:
    cup_home = np.array([0.18, 0.42, 0.75])

    def hands(times: np.ndarray, kin: Kinematics) -> dict[str, np.ndarray]:
        rest = _rest_hand(kin, "r")
        grasp = cup_home + np.array([0.02, -0.07, 0.12])
        lifted = np.array([0.0, 0.40, 1.00])
        reach = sy.smoothstep((times - 0.4) / 1.0)[:, None]
        lift = sy.smoothstep((times - 1.6) / 0.8)[:, None]
        back = sy.smoothstep((times - 3.6) / 0.8)[:, None]
        home = sy.smoothstep((times - 4.6) / 0.9)[:, None]
        target = rest + reach * (grasp - rest)
        target = target + (lift - back) * (lifted - grasp)
        return {"r": target + home * (rest - grasp)}

    tilt = {
        "RWy": lambda t: -1.0 * np.exp(-(((t - 3.0) / 0.45) ** 2)),
        "REz": lambda t: 0.6 * np.exp(-(((t - 3.0) / 0.45) ** 2)),
        "LSy": lambda t: np.full(t.size, 0.1),
        "LEx": lambda t: np.full(t.size, 0.2),
    }
    take = _standing_with_hands("pour_cup", "s02", 6.0, hands, tilt)
    subject = take.subjects[0]
    times = subject.synthesis.times
    held = (times >= 1.45) & (times <= 4.55)
    grasp_frame = int(np.argmax(held))
    release_frame = int(len(held) - np.argmax(held[::-1]) - 1)
    hand = sy.segment_trajectory(subject.kin, subject.synthesis.q, "r_hand")
    cup_start = pin.SE3(np.eye(3), cup_home)
    grasp = hand[grasp_frame].inverse() * cup_start
    in_hand = _hold(subject.kin, subject.synthesis.q, grasp)
    rotation = np.repeat(np.eye(3)[None], times.size, 0)
    translation = np.repeat(cup_home[None], times.size, 0)
    rotation[held] = in_hand.rotation[held]
    translation[held] = in_hand.translation[held]
    rotation[release_frame:] = in_hand.rotation[release_frame]
    translation[release_frame:] = in_hand.translation[release_frame]
    take.objects["cup"] = Placement(rotation, translation)
    take.objects["table"] = static_placement(times.size, (0.0, 0.55, 0.0))
    return take


def _whisk() -> Take:
    bowl = np.array([0.05, 0.42, 0.75])

    def hands(times: np.ndarray, kin: Kinematics) -> dict[str, np.ndarray]:
        rest_r, rest_l = _rest_hand(kin, "r"), _rest_hand(kin, "l")
        above = bowl + np.array([0.0, -0.02, 0.30])
        stir = sy.smoothstep((times - 0.5) / 1.0)[:, None]
        done = sy.smoothstep((times - 4.5) / 0.9)[:, None]
        angle = 2 * np.pi * 1.5 * times
        circle = 0.05 * np.stack([np.cos(angle), np.sin(angle), np.zeros(times.size)], 1)
        right = rest_r + stir * (above - rest_r) + stir * (1 - done) * circle
        right = right + done * (rest_r - above)
        rim = bowl + np.array([-0.14, -0.02, 0.12])
        left = rest_l + stir * (rim - rest_l) + done * (rest_l - rim)
        return {"r": right, "l": left}

    take = _standing_with_hands("whisk_bowl", "s03", 6.0, hands, {})
    subject = take.subjects[0]
    times = subject.synthesis.times
    grasp = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.3, 0.0), np.array([0.0, 0.02, -0.09]))
    take.objects["whisk"] = _hold(subject.kin, subject.synthesis.q, grasp)
    take.objects["bowl"] = static_placement(times.size, bowl)
    take.objects["table"] = static_placement(times.size, (0.0, 0.55, 0.0))
    return take


def _two_subjects() -> Take:
    times = sy.frame_times(5.0, RATE_HZ)
    first = _gait(
        "s01", times, 1.0, step_frequency=1.75, duty=0.62, prefix="s01", start=(-0.7, 0.0)
    )
    second = _gait(
        "s02", times, 1.1, step_frequency=1.8, duty=0.62, prefix="s02", start=(0.7, 5.0), yaw0=np.pi
    )
    return Take("two_subjects_passing", [first, second])


def _gaps_and_noise() -> Take:
    take = _walk("walk_gaps_noise", "s03", 1.0, 5.0)
    take.marker_noise_m = 0.0015
    take.gaps = [
        ("LWPS", 1.0, 2.6),
        ("RKNE", 2.0, 2.3),
        ("LASI", 3.1, 3.4),
        ("C7", 0.5, 0.7),
        ("*", 3.8, 4.1),
    ]
    return take


def _motions() -> list[tuple[Callable[[], Take], dict]]:
    """Every sample motion: a function making it, and its metadata (tags, comment, ...)."""
    walking = ["locomotion/bipedal/walk"]
    return [
        (
            partial(_walk, "walk_slow", "s01", 0.6, 5.0),
            {
                "tags": [*walking, "speed/slow", "direction/forward"],
                "comment": "Slow walk in a straight line. <script>alert('not escaped')</script>",
            },
        ),
        (
            _walk_medium_with_plates,
            {
                "tags": [*walking, "speed/medium", "direction/forward", "force_plate"],
                "comment": "Walk at a comfortable speed over two force plates.",
            },
        ),
        (
            partial(_walk, "walk_fast", "s03", 1.7, 4.0),
            {"tags": [*walking, "speed/fast", "direction/forward"], "comment": "Brisk walk."},
        ),
        (
            partial(_walk, "walk_backward", "s01", 0.5, 5.0, direction=np.pi, step_frequency=1.5),
            {"tags": [*walking, "backward", "speed/slow"], "comment": "Walking backwards."},
        ),
        (
            partial(
                _walk, "walk_sideways", "s02", 0.4, 5.0, direction=np.pi / 2, step_frequency=1.4
            ),
            {
                "tags": [*walking, "sideward", "direction/left"],
                "comment": "Side steps to the left.",
            },
        ),
        (_run, {"tags": ["run", "speed/fast", "direction/forward"], "comment": "Running."}),
        (
            _turn,
            {
                "tags": [*walking, "turn", "direction/left"],
                "comment": "Walk with a 90° turn to the left.",
            },
        ),
        (_stairs, {"tags": ["go upstairs", "walk"], "comment": "Walking up four steps."}),
        (
            _beam,
            {
                "tags": ["balance", "walk", "speed/slow"],
                "comment": "Tandem walk on a balance beam.",
            },
        ),
        (
            _push_recovery,
            {
                "tags": [
                    "perturbation/origin/behind",
                    "result/recovery",
                    "strength/medium",
                    "stand",
                    "force_1D",
                    "imu_bosch",
                ],
                "comment": "Standing subject pushed from behind with a hand-held force sensor; "
                "recovery step. Chest IMU.",
            },
        ),
        (_pour, {"tags": ["pour", "grasp", "right handed"], "comment": "Pouring from a cup."}),
        (
            _whisk,
            {
                "tags": ["stir", "bimanual", "right handed"],
                "comment": "Whisking in a bowl held with the left hand.",
            },
        ),
        (
            _two_subjects,
            {
                "tags": [*walking, "direction/forward"],
                "comment": "Two subjects walking past each other.",
            },
        ),
        (
            _gaps_and_noise,
            {
                "tags": [*walking, "speed/medium"],
                "comment": "Walk with marker gaps, a full dropout and 1.5 mm noise.",
            },
        ),
    ]


# --- Writing the raw dataset ----------------------------------------------------------------


def _yaml(data: object) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100)


def _boxes(corners: Sequence[tuple[Sequence[float], Sequence[float]]]):
    """Vertices and faces (1-based) of boxes between (low, high) corners."""
    vertices, faces = [], []
    for low, high in corners:
        first = len(vertices)
        vertices += [(x, y, z) for z in (low[2], high[2]) for y in (low[1], high[1])
                     for x in (low[0], high[0])]
        faces += [tuple(first + i for i in face) for face in
                  ((1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5),
                   (2, 6, 8, 4))]
    return vertices, faces


def _mesh_obj(shape: tuple[str, tuple[float, ...]], segments: int = 24) -> str:
    """Wavefront OBJ of a box (sx, sy, sz; base at z = 0, centred), a flight of steps (width,
    run, rise, count, depth of the top step; a block per step, rising along y from y = 0) or a
    cylinder (r, h)."""
    kind, size = shape
    if kind == "box":
        sx, sy_, sz = size
        vertices, faces = _boxes([((-sx / 2, -sy_ / 2, 0.0), (sx / 2, sy_ / 2, sz))])
    elif kind == "steps":
        width, run, rise, count, top = size
        vertices, faces = _boxes([
            ((-width / 2, run * k, 0.0),
             (width / 2, run * k + (top if k == count - 1 else run), rise * (k + 1)))
            for k in range(int(count))])
    else:
        radius, height = size
        angles = 2 * np.pi * np.arange(segments) / segments
        vertices = [
            (radius * np.cos(a), radius * np.sin(a), z) for z in (0.0, height) for a in angles
        ]
        faces = [
            (i + 1, (i + 1) % segments + 1, (i + 1) % segments + 1 + segments, i + 1 + segments)
            for i in range(segments)
        ]
        faces.append(tuple(range(segments, 0, -1)))
    lines = ["# MotionDB sample object mesh, metres"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(i) for i in face) for face in faces]
    return "\n".join(lines) + "\n"


def _anthropometrics(subject: str) -> dict[str, float]:
    """Manual measurements (mm) of a sample subject: model proportions ± 3 %, some missing."""
    rng = np.random.default_rng(SEED + int(subject[1:]))
    height_mm = SUBJECTS[subject]["height"] * 1000.0
    values = {}
    for name, fraction in _ANTHROPOMETRY.items():
        value = fraction * height_mm * (1.0 + rng.uniform(-0.03, 0.03))
        if rng.uniform() > 0.12:  # a few measurements were not taken
            values[name] = round(float(value), 1)
    return values


def _body_points(kin: Kinematics, q: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Joint-centre points (n, k, 3) of the non-finger segments and bones between them."""
    names = [
        s.name
        for s in kin.body.segments
        if s.name.split("_", 1)[-1].split("_")[0]
        not in {"thumb", "index", "middle", "ring", "little", "eye"}
    ]
    data = kin.new_data()
    points = []
    for row in q:
        poses = segment_poses(kin, row, data)
        points.append([poses[n].translation for n in names])
    index = {n: i for i, n in enumerate(names)}
    bones = [
        (index[s.parent], index[s.name])
        for s in kin.body.segments
        if s.name in index and s.parent in index
    ]
    return np.array(points), bones


def _c3d_markers(take: Take, rng: np.random.Generator) -> tuple[list[str], np.ndarray]:
    labels: list[str] = []
    columns = []
    for subject in take.subjects:
        markers = sy.markers_of(subject.kin, subject.synthesis.q)
        labels += [
            f"{subject.prefix}:{n}" if subject.prefix else n for n in subject.kin.marker_names
        ]
        columns.append(markers)
    for object_id, placement in take.objects.items():
        labels += list(OBJECTS[object_id].markers)
        columns.append(placement.markers(OBJECTS[object_id]))
    points = np.concatenate(columns, axis=1)
    points = points + rng.normal(0.0, take.marker_noise_m, points.shape)
    for name, start, stop in take.gaps:
        first, last = round(start * RATE_HZ), round(stop * RATE_HZ)
        for i, label in enumerate(labels):
            if name == "*" or label.split(":")[-1] == name:
                points[first:last, i] = np.nan
    return labels, points


def _truth_table(take: Take) -> pa.Table:
    """Ground truth: per subject and frame the configuration (one column per coordinate)."""
    columns: dict[str, list] = {"subject": [], "frame": [], "time_s": []}
    coordinate_names = take.subjects[0].kin.coordinate_names
    for name in coordinate_names:
        columns[name] = []
    for side in ("l", "r"):
        columns[f"{side}_foot_contact"] = []
    for subject in take.subjects:
        syn = subject.synthesis
        columns["subject"] += [subject.subject] * syn.times.size
        columns["frame"] += list(range(syn.times.size))
        columns["time_s"] += syn.times.tolist()
        for i, name in enumerate(coordinate_names):
            columns[name] += syn.q[:, i].tolist()
        for side in ("l", "r"):
            columns[f"{side}_foot_contact"] += syn.contacts[side].tolist()
    return pa.table(columns)


def _contact_truth(take: Take) -> pa.Table:
    """Ground truth contacts: per subject, frame and foot, whether the foot is in a planned
    stance that the legs held (the feet are the only supports of the sample's motions)."""
    columns: dict[str, list] = {"subject": [], "frame": [], "time_s": [], "segment": [],
                                "in_contact": []}
    for subject in take.subjects:
        syn = subject.synthesis
        for k, t in enumerate(syn.times.tolist()):
            for side in ("l", "r"):
                columns["subject"].append(subject.subject)
                columns["frame"].append(k)
                columns["time_s"].append(t)
                columns["segment"].append(f"{side}_foot")
                columns["in_contact"].append(bool(syn.contacts[side][k]))
    return pa.table(columns)


def _dynamics_truth(take: Take) -> tuple[pa.Table, pa.Table]:
    """Ground truth of the balanced subjects' dynamics: joint torques (long; the joints the
    markers fit) and the root residual wrench (≈ 0: the feet's loads explain the motion)."""
    torques: dict[str, list] = {"subject": [], "frame": [], "time_s": [], "joint": [],
                                "torque_nm": []}
    residuals: dict[str, list] = {"subject": [], "frame": [], "time_s": [],
                                  **{f"{k}{a}_{u}": [] for k, u in (("f", "n"), ("m", "nm"))
                                     for a in "xyz"}}
    for subject in take.subjects:
        if subject.motion is None:
            continue
        kin, times = subject.kin, subject.synthesis.times
        tau = sd.true_torques(kin, subject.motion, foot_loads(subject))
        joints = kin.body.joint_set("markers")
        index = [kin.coordinate_names.index(j) for j in joints]
        n = times.size
        torques["subject"] += [subject.subject] * (n * len(joints))
        torques["frame"] += np.repeat(np.arange(n), len(joints)).tolist()
        torques["time_s"] += np.repeat(times, len(joints)).tolist()
        torques["joint"] += list(joints) * n
        torques["torque_nm"] += tau[:, index].reshape(-1).tolist()
        wrench = root_residuals(kin, subject.motion.q, tau)
        residuals["subject"] += [subject.subject] * n
        residuals["frame"] += list(range(n))
        residuals["time_s"] += times.tolist()
        for i, key in enumerate(list(residuals)[3:]):
            residuals[key] += wrench[:, i].tolist()
    return pa.table(torques), pa.table(residuals)


def _object_truth(take: Take) -> pa.Table:
    columns: dict[str, list] = {"object": [], "frame": [], "time_s": []}
    for key in ("x_m", "y_m", "z_m", *(f"r{i}{j}" for i in range(3) for j in range(3))):
        columns[key] = []
    times = take.subjects[0].synthesis.times
    for object_id, placement in take.objects.items():
        columns["object"] += [object_id] * times.size
        columns["frame"] += list(range(times.size))
        columns["time_s"] += times.tolist()
        for axis, key in enumerate(("x_m", "y_m", "z_m")):
            columns[key] += placement.translation[:, axis].tolist()
        for i in range(3):
            for j in range(3):
                columns[f"r{i}{j}"] += placement.rotation[:, i, j].tolist()
    return pa.table(columns)


def _write_parquet(path: Path, table: pa.Table) -> None:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    write_atomic(path, sink.getvalue().to_pybytes())


def _write_take(
    root: Path, take: Take, meta: dict, rng: np.random.Generator, video: bool = True
) -> None:
    folder = root / "motions" / take.motion_id
    labels, points = _c3d_markers(take, rng)
    events = [e for s in take.subjects for e in _events(s)] if len(take.subjects) == 1 else []
    c3d_name = f"{take.motion_id}.c3d"
    write_c3d(
        folder / c3d_name,
        rate_hz=RATE_HZ,
        labels=labels,
        points_m=points,
        analog_rate_hz=ANALOG_RATE_HZ if (take.analogs or take.force_plates) else None,
        analogs=take.analogs,
        force_plates=take.force_plates,
        events=events,
        subject_names=[s.subject for s in take.subjects if s.prefix],
    )
    files = [{"path": c3d_name, "kind": "c3d", "visibility": "public"}]
    if video:
        files.append(_write_video(folder, take))
    spec = {
        "subjects": [
            {"id": s.subject, "marker_set": "kit", "prefix": s.prefix} for s in take.subjects
        ],
        "objects": [{"id": o, "prefix": ""} for o in take.objects],
        "tags": meta["tags"],
        "date": SAMPLE_DATE,
        **({"session": meta["session"]} if "session" in meta else {}),
        "institution": "motiondb-lab",
        "project": "sample",
        "comment": meta["comment"],
        "files": files,
    }
    if not spec["objects"]:
        del spec["objects"]
    write_atomic(folder / "motion.yaml", _yaml(spec))
    truth = root / "ground_truth" / take.motion_id
    _write_parquet(truth / "joint_angles.parquet", _truth_table(take))
    _write_parquet(truth / "contacts.parquet", _contact_truth(take))
    if take.objects:
        _write_parquet(truth / "object_poses.parquet", _object_truth(take))
    if any(s.motion is not None for s in take.subjects):
        torques, residuals = _dynamics_truth(take)
        _write_parquet(truth / "joint_torques.parquet", torques)
        _write_parquet(truth / "root_residuals.parquet", residuals)


def _write_video(folder: Path, take: Take) -> dict:
    """Render the take's stick-figure video into ``folder``; its entry of motion.yaml."""
    figure, bones = _body_points(take.subjects[0].kin, take.subjects[0].synthesis.q)
    groups = []
    for other in take.subjects[1:]:
        extra, extra_bones = _body_points(other.kin, other.synthesis.q)
        groups.append(PointGroup(extra, (40, 90, 200), extra_bones))
    for object_id, placement in take.objects.items():
        groups.append(PointGroup(placement.markers(OBJECTS[object_id]), (200, 60, 40)))
    video_name = f"{take.motion_id}_cam1.mp4"
    render_stick_figure(
        figure, bones, RATE_HZ, folder / video_name, video_fps=VIDEO_FPS, groups=groups
    )
    return {
        "path": video_name,
        "kind": "video",
        "visibility": "public",
        "sync_offset_s": 0.0,
        "camera": "cam1",
    }


def _write_common(root: Path) -> None:
    dataset = {
        "name": "MotionDB synthetic sample",
        "version": "1.0.0",
        "license": "CC-BY-4.0",
        "citation": {"text": "MotionDB synthetic sample dataset, generated by motiondb.sample."},
        "description": "Synthetic whole-body motions of the scaled MMM model with known ground "
        "truth, generated deterministically by MotionDB.",
        "institutions": [{"id": "motiondb-lab", "name": "MotionDB Reference Lab", "country": "DE"}],
        "projects": [{"id": "sample", "name": "Synthetic sample", "institution": "motiondb-lab"}],
    }
    write_atomic(root / "dataset.yaml", _yaml(dataset))
    for subject, spec in SUBJECTS.items():
        data = {k: v for k, v in spec.items() if k != "private"}
        data["anthropometrics"] = _anthropometrics(subject)
        data["private"] = spec["private"]
        write_atomic(root / "subjects" / f"{subject}.yaml", _yaml(data))
    for object_id, model in OBJECTS.items():
        data = {
            "label": model.label,
            "kind": model.kind,
            "markers": {k: list(v) for k, v in model.markers.items()},
            "mesh": f"{object_id}.obj",
            "description": model.description,
        }
        if model.mass_kg is not None:
            data["mass"] = model.mass_kg
        write_atomic(root / "objects" / f"{object_id}.yaml", _yaml(data))
        write_atomic(root / "objects" / f"{object_id}.obj", _mesh_obj(model.shape))


def write_sample(root: str | Path, only: Collection[int] | None = None) -> list[str]:
    """Write the sample raw dataset to ``root`` (``only``: just the motions with these
    indices, for tests); returns the motion ids written."""
    root = Path(root)
    _write_common(root)
    ids = []
    for i, (make, meta) in enumerate(_motions()):
        if only is not None and i not in only:
            continue
        take = make()
        _write_take(root, take, meta, np.random.default_rng(SEED + 100 + i))
        ids.append(take.motion_id)
    return ids


CALIBRATION_SUBJECT = "s02"


def _reach(motion_id: str, seconds: float, phase: float) -> Take:
    """The calibration subject standing and reaching forward, up and out with both hands in
    turn (elbows flexing and stretching: what tells forearm from upper-arm length)."""

    def hands(times: np.ndarray, kin: Kinematics) -> dict[str, np.ndarray]:
        size = kin.body.height / 1.75
        out = {}
        for k, side in enumerate("rl"):
            rest = _rest_hand(kin, side)
            sign = 1.0 if side == "r" else -1.0
            angle = 2 * np.pi * 0.4 * times + phase + k * np.pi
            reach = size * np.stack([sign * (0.10 + 0.12 * np.cos(angle)),
                                     0.22 + 0.18 * np.sin(angle),
                                     0.15 + 0.20 * np.sin(0.5 * angle) ** 2], 1)
            out[side] = rest + sy.smoothstep(times / 0.6)[:, None] * reach
        return out

    return _standing_with_hands(motion_id, CALIBRATION_SUBJECT, seconds, hands, {},
                                perturbation=PERTURBATION)


def write_calibration_sample(root: str | Path, n_motions: int = 4, seconds: float = 3.0,
                             static_trial: bool = False) -> list[str]:
    """Write ``n_motions`` motions of one subject in one session whose real body and marker
    placement differ from the height-scaled model (:data:`PERTURBATION`), walks at several
    speeds and reaching, without video; with ``static_trial``, a second session of the same
    subject (:data:`STATIC_SESSION`: a walk and a reach) whose reach names a reference trial
    (``static.c3d``: 2 s of reaching, standing) as ``subjects[].static_trial``. The truth goes
    to ``ground_truth/calibration.json`` (subject, scale factors by group, marker offset
    changes in m: the same in both sessions)."""
    root = Path(root)
    _write_common(root)
    ids = []
    for i in range(n_motions + 2 * static_trial):
        speed = (0.7, 1.0, 1.3, 1.6)[i % 4]
        session = {} if i < n_motions else {"session": STATIC_SESSION}
        if i % 2:
            take = _reach(f"calib_reach_{i:02d}", seconds, phase=0.9 * i)
            meta = {"tags": ["motion/manipulation"], "comment": "Reaching (calibration sample).",
                    **session}
        else:
            take = _walk(f"calib_walk_{i:02d}", CALIBRATION_SUBJECT, speed, seconds,
                         perturbation=PERTURBATION, yaw0=0.7 * i)
            meta = {"tags": ["walk"], "comment": f"Walk at {speed:.1f} m/s (calibration sample).",
                    **session}
        _write_take(root, take, meta, np.random.default_rng(SEED + 2000 + i), video=False)
        ids.append(take.motion_id)
    if static_trial:
        folder = root / "motions" / ids[-1]
        trial = _reach("static", 2.0, phase=2.0)
        labels, points = _c3d_markers(trial, np.random.default_rng(SEED + 3000))
        write_c3d(folder / "static.c3d", rate_hz=RATE_HZ, labels=labels, points_m=points)
        spec = yaml.safe_load((folder / "motion.yaml").read_text(encoding="utf-8"))
        spec["subjects"][0]["static_trial"] = "static.c3d"
        write_atomic(folder / "motion.yaml", _yaml(spec))
    truth = {"subject_id": CALIBRATION_SUBJECT, "scale_factors": PERTURBATION["scale_factors"],
             "offset_changes_m": {k: list(v) for k, v in PERTURBATION["offset_changes_m"].items()}}
    write_atomic(root / "ground_truth" / "calibration.json",
                 json.dumps(truth, indent=1, sort_keys=True) + "\n")
    return ids


def write_scale_sample(
    root: str | Path, n_motions: int, seconds: float = 2.0, video: bool = True
) -> list[str]:
    """Write ``n_motions`` short walks (varied subject and speed) for scale tests, each with a
    stick-figure video unless ``video`` is false."""
    root = Path(root)
    _write_common(root)
    rng = np.random.default_rng(SEED)
    ids = []
    subjects = sorted(SUBJECTS)
    for i in range(n_motions):
        speed = float(rng.uniform(0.5, 1.6))
        take = _walk(f"walk_{i:05d}", subjects[i % len(subjects)], speed, seconds)
        label = "slow" if speed < 0.8 else "medium" if speed < 1.3 else "fast"
        meta = {"tags": ["walk", f"speed/{label}"], "comment": f"Walk at {speed:.2f} m/s."}
        _write_take(root, take, meta, np.random.default_rng(SEED + 1000 + i), video)
        ids.append(take.motion_id)
    return ids
