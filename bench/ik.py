"""Inverse-kinematics benchmark: speed and accuracy of MotionDB's marker IK against references.

For each dataset, every method fits the same frames on the same scaled MMM model and marker set
(joint set ``markers``: the whole body without fingers and eyes):

- ``subplex``: :class:`motiondb.recon.ik.Solver` with NLopt's LN_SBPLX, the seed paper's method
  (slow: only the first ``--subplex-frames`` frames, on one dataset per group unless
  ``--subplex-all``); ``lm`` is run again on exactly those frames for the comparison.
- ``lm``: the default bounded Levenberg–Marquardt solver.
- ``lm+calib``: ``lm`` on the subject-calibrated model of ``motiondb.recon.calibration``,
  calibrated on the first half of the frames and scored on the second half (out of sample in
  time; n/a while that module is not importable).
- ``lm+calib(other)``: ``lm`` on every frame on the model calibrated on another recording of
  the same subject (out of sample across motions), against ``lm`` (height-scaled) on the same
  frames. Synthetic: the calibration sample's subject, whose body and marker placement differ
  from the height-scaled model (:data:`CROSS_MOTION`); n/a on the plain sample (generated on the
  height-scaled model) and on real recordings without another one of their subject.
- ``opensim``: OpenSim's InverseKinematicsTool (default accuracy 1e-5) on the model exported by
  :func:`to_osim` (the coordinates outside the joint set locked at 0, the root's default pose set
  to the pelvis fit ``lm`` starts from) and the markers written to a .trc file here; its .mot is
  read back. Only the first ``--opensim-frames`` frames (about 6 frames/s); ``lm`` is run again
  on exactly those frames for the comparison.
- ``mmmtools``: on the real KIT data, MMMTools' own joint angles (the error baseline).

Whole recordings (every frame of the real CMU/HDM05, Plug-in Gait and KIT files): ``lm`` with
its tracking warm start (``IKOptions.warm_start="velocity"``: a damped velocity prediction of
the pose and the damping carried over) against the previous-pose warm start (``"previous"``),
both in this process: frames per CPU-second, LM iterations per frame, mean and 95th-percentile
per-frame marker error, and the largest joint-angle difference between the two fits.

Every error is computed the same way, with MotionDB's forward kinematics of the method's
configurations against the observed markers: per frame the mean marker distance, then the mean
over frames ("mean") and the largest per-frame mean ("worst frame"). On synthetic data the joint
RMS error is over the joint set's joints against the ground truth.

Rates are frames per second of fitting alone (model building, file writing and OpenSim's setup
excluded), in CPU seconds of this single-threaded process pinned to one core, so per core even
on a loaded machine; ``lm`` times are the median of ``--repeats`` runs. OpenSim's time is that
of its frames minus a one-frame run (model loading, initSystem, first assembly), so its first
frame is not counted while lm's cold first frame is: the speed ratio errs in OpenSim's favour.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import statistics
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pinocchio as pin
import pyarrow.parquet as pq
import yaml

from motiondb.body.kinematics import Kinematics, build, marker_positions
from motiondb.body.model import ROOT_RPY, MarkerSet, load_marker_sets, load_model, scale
from motiondb.formats import c3d
from motiondb.formats.mmm import read_mmm
from motiondb.formats.opensim import to_trc
from motiondb.formats.osim import to_osim
from motiondb.recon.ik import IKOptions, Solver
from motiondb.resources import PROJECT_ROOT, SHARED_DATA
from motiondb.sample.writer import (
    MARKER_NOISE_M,
    PERTURBATION,
    write_calibration_sample,
    write_sample,
)

JOINT_SET = "markers"
MASS_KG = 70.0  # body mass when it is unknown: irrelevant to kinematics
SYNTHETIC = {0: "walk_slow", 5: "run_forward", 10: "pour_cup"}  # write_sample index: motion
CROSS_MOTION = {  # write_calibration_sample motion: the motion of the same subject it is
    "calib_walk_02": "calib_reach_01",  # calibrated on (a reach for a walk and vice versa)
    "calib_reach_03": "calib_walk_00",
}
NO_OTHER = "n/a: no other recording of this subject in the reference data"
PLAIN_SUBJECT = ("n/a: subject generated on the height-scaled model (nothing to calibrate); "
                 "cross-motion on the calibration sample's cases")
KIT_FILE = "mmm/kit-bimanual/Cut_files_motions_3021_Cut1_c_0_05cm_03.xml"
KIT_MOTION = "true_1723"
WHOLEBODY = (  # file in c3d/wholebody/, marker set
    ("HDM_bd_05-01_01_120.c3d", "cmu"),
    ("135_02.c3d", "cmu"),
    ("kinematics_tennis_serve.c3d", "plugin_gait"),
)
KIT_WHOLE = (  # file under mmm/, subject motion: whole recordings
    (KIT_FILE, KIT_MOTION),
    ("mmm/kit-bimanual/Pour_files_motions_2967_Pour1_cs_ms_0_20l_04.xml", "true_1480"),
)
OPENSIM_ACCURACY = 1e-5
CALIBRATION_FRAMES = 20
CROSS_METHOD = "lm+calib(other)"
TARGET_CROSS_REDUCTION = 0.40  # cross-motion calibrated mean error below the height-scaled one

CLOCK = time.process_time
"""Fitting is timed in CPU seconds of this (single-threaded, pinned) process: frames per
CPU-second are frames per second per core, also while other work loads the machine."""

TARGET_LM_FPS = 2000.0
TARGET_SUBPLEX_RATIO = 50.0
TARGET_OPENSIM_RATIO = 10.0
TARGET_RMS_DEG = 1.0
TARGET_WHOLE_FPS = 3000.0
TARGET_WHOLE_ERROR = 0.01  # relative change of the mean marker error against the baseline


# --- data -----------------------------------------------------------------------------------


@dataclass
class Case:
    """One dataset: model, observed markers (n, m, 3) in the model's marker order, references."""

    name: str
    group: str  # synthetic | kit | wholebody
    kin: Kinematics
    marker_set: MarkerSet
    markers: np.ndarray
    rate_hz: float
    truth: np.ndarray | None = None  # (n, nq) ground-truth configurations
    reference: np.ndarray | None = None  # (n, nq) MMMTools' own fit
    note: str = ""
    other: Case | str = NO_OTHER  # another recording of the subject, or why there is none


@dataclass
class Result:
    """One row of the table; ``seconds`` is the fitting time of ``frames`` frames."""

    dataset: str
    method: str
    frames: int = 0
    fitted: int = 0
    seconds: float | None = None
    mean_mm: float | None = None
    worst_mm: float | None = None
    rms_deg: float | None = None
    note: str = ""
    timed_frames: int | None = None  # frames the time covers, when not all (OpenSim)
    subset: bool = False  # lm on the first frames only, to compare with subplex or OpenSim
    objective_m2: float | None = None  # Σ over frames and markers of squared distances

    @property
    def fps(self) -> float | None:
        """Fitted frames per second of fitting (none when no frame was fitted)."""
        if self.seconds is None or self.seconds <= 0 or not self.fitted:
            return None
        return (self.timed_frames or self.fitted) / self.seconds


@dataclass
class Report:
    """All rows of one run, and notes on the datasets."""

    rows: list[Result] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def find(self, dataset: str, method: str) -> Result | None:
        """The row of ``method`` on ``dataset`` that has numbers, if any."""
        for row in self.rows:
            if row.dataset == dataset and row.method == method and row.frames:
                return row
        return None


def _sample_case(root: Path, motion: str, frames: int, note: str = "") -> Case:
    """The first ``frames`` frames of a sample motion under ``root`` on its subject's
    height-scaled model, with the ground truth."""
    folder = root / "motions" / motion
    spec = yaml.safe_load((folder / "motion.yaml").read_text())
    subject = spec["subjects"][0]["id"]
    info = yaml.safe_load((root / "subjects" / f"{subject}.yaml").read_text())
    marker_set = load_marker_sets()[spec["subjects"][0]["marker_set"]]
    kin = build(scale(load_model(), info["height"], info["mass"]), marker_set)
    recording = c3d.read_c3d(folder / f"{motion}.c3d")
    columns = [recording.labels.index(n) for n in kin.marker_names]
    table = pq.read_table(root / "ground_truth" / motion / "joint_angles.parquet").to_pandas()
    truth = table[table.subject == subject][list(kin.coordinate_names)].to_numpy()
    n = min(frames, recording.n_frames)
    return Case(
        f"synthetic {motion}",
        "synthetic",
        kin,
        marker_set,
        recording.markers[:n, columns],
        recording.rate_hz,
        truth=truth[:n],
        note=f"subject {subject}, {info['height']} m, noise {MARKER_NOISE_M * 1e3:g} mm{note}",
    )


def _synthetic_cases(root: Path, frames: int) -> list[Case]:
    """The plain sample's :data:`SYNTHETIC` motions (generated on the height-scaled model), then
    the calibration sample's (:func:`_calibration_cases`)."""
    plain = root / "sample"
    cases = [replace(_sample_case(plain, motion, frames), other=PLAIN_SUBJECT)
             for motion in write_sample(plain, only=set(SYNTHETIC))]
    return cases + _calibration_cases(root / "calibration", frames)


def _calibration_cases(root: Path, frames: int) -> list[Case]:
    """The calibration sample's :data:`CROSS_MOTION` motions (written to ``root``), each with
    every frame of the motion it is calibrated on as ``other``."""
    write_calibration_sample(root)
    scales = [abs(f - 1.0) * 100 for f in PERTURBATION["scale_factors"].values()]
    moved = [float(np.linalg.norm(v)) * 1e3 for v in PERTURBATION["offset_changes_m"].values()]
    note = (f"; calibration sample: segments {min(scales):.0f}–{max(scales):.0f} % longer or "
            f"shorter and {len(moved)} markers {min(moved):.0f}–{max(moved):.0f} mm off the "
            "height-scaled model")
    return [replace(_sample_case(root, motion, frames, note),
                    other=_sample_case(root, source, sys.maxsize))
            for motion, source in CROSS_MOTION.items()]


def _kit_case(frames: int, file: str = KIT_FILE, name: str = KIT_MOTION) -> Case | str:
    path = SHARED_DATA / file
    if not path.is_file():
        return f"n/a: {path} not found"
    motion = next(m for m in read_mmm(path) if m.name == name)
    marker_set = load_marker_sets()["kit"]
    kin = build(scale(load_model(), motion.height_m, motion.mass_kg), marker_set)
    markers = motion.markers_m[:, [motion.marker_names.index(n) for n in kin.marker_names]]
    index = {n: i for i, n in enumerate(kin.coordinate_names)}
    columns = [index[n] for n in motion.joint_names]
    reference = np.zeros((len(motion.joint_angles_rad), kin.nq))
    reference[:, :3] = motion.root_position_m
    reference[:, ROOT_RPY] = motion.root_rpy_rad
    reference[:, columns] = motion.joint_angles_rad
    n = min(frames, len(markers), len(reference))
    rate = 1.0 / float(np.median(np.diff(motion.marker_times_s)))
    return Case(
        f"KIT {name}",
        "kit",
        kin,
        marker_set,
        markers[:n],
        rate,
        reference=reference[:n],
        note=f"{path.name}, {motion.height_m} m, {rate:g} Hz",
    )


def _kit_other(file: str, name: str) -> Case | str:
    """Every frame of another :data:`KIT_WHOLE` recording of the subject of ``file``'s motion
    ``name`` (the same height and mass: the files name no subject), or why there is none."""
    subject = next(m for m in read_mmm(SHARED_DATA / file) if m.name == name)
    others = []
    for other_file, other_name in KIT_WHOLE:
        path = SHARED_DATA / other_file
        if other_file == file or not path.is_file():
            continue
        motion = next(m for m in read_mmm(path) if m.name == other_name)
        if (motion.height_m, motion.mass_kg) == (subject.height_m, subject.mass_kg):
            return _kit_case(sys.maxsize, other_file, other_name)
        others.append(f"{other_name} of {path.name.split('_')[0]} is {motion.height_m} m, "
                      f"{motion.mass_kg:g} kg")
    if not others:
        return NO_OTHER
    return (f"{NO_OTHER} ({'; '.join(others)}; this subject {subject.height_m} m, "
            f"{subject.mass_kg:g} kg)")


def estimate_height(marker_set: MarkerSet, markers: np.ndarray) -> float:
    """Body height (m) from head and heel markers: their distance in the most upright frames.

    On the normalised model (1 m) standing in its neutral pose the mean of the markers on the
    head is a known distance above the mean of those on the hindfeet; the observed distance is
    taken at its 95th percentile over frames (standing frames, robust to a bad one) and divided
    by it. Axis-agnostic: distances, not heights, so y-up recordings work too.
    """
    head = [i for i, m in enumerate(marker_set.markers) if m.segment == "head"]
    heel = [i for i, m in enumerate(marker_set.markers) if m.segment.endswith("hindfoot")]
    if not head or not heel:
        raise ValueError(f"marker set {marker_set.name!r} has no head or hindfoot markers")
    kin = build(load_model(), marker_set)
    neutral = marker_positions(kin, kin.neutral())
    model_distance = np.linalg.norm(neutral[head].mean(axis=0) - neutral[heel].mean(axis=0))
    seen = np.isfinite(markers[:, head + heel]).all(axis=(1, 2))
    observed = markers[seen]
    distance = np.linalg.norm(
        observed[:, head].mean(axis=1) - observed[:, heel].mean(axis=1), axis=1
    )
    return float(np.percentile(distance, 95) / model_distance)


def _wholebody_case(file: str, set_name: str, frames: int) -> Case | str:
    path = SHARED_DATA / "c3d" / "wholebody" / file
    if not path.is_file():
        return f"n/a: {path} not found"
    sets = load_marker_sets()
    if set_name not in sets:
        return f"n/a: marker set {set_name!r} not in config/model/markersets/"
    marker_set = sets[set_name]
    recording = c3d.read_c3d(path)
    column = {label: i for i, label in enumerate(recording.labels) if not label.startswith("*")}
    observed = np.full((recording.n_frames, len(marker_set.markers), 3), np.nan)
    found = [i for i, label in enumerate(marker_set.labels) if label in column]
    observed[:, found] = recording.markers[:, [column[marker_set.labels[i]] for i in found]]
    height = estimate_height(marker_set, observed)
    kin = build(scale(load_model(), height, MASS_KG), marker_set)
    n = min(frames, recording.n_frames)
    return Case(
        f"{path.stem} ({set_name})",
        "wholebody",
        kin,
        marker_set,
        observed[:n],
        recording.rate_hz,
        note=f"height {height:.3f} m estimated from head-heel marker distance, "
        f"{len(found)}/{len(marker_set.markers)} markers in file, {recording.rate_hz:g} Hz",
    )


# --- scoring --------------------------------------------------------------------------------


def frame_errors(
    kin: Kinematics, q: np.ndarray, markers: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame mean marker distance (m) and sum of squared distances (m², the IK objective
    with unit weights) of ``kin`` at ``q`` to ``markers`` (NaN: not fitted)."""
    data = kin.new_data()
    mean, squares = np.full(len(q), np.nan), np.full(len(q), np.nan)
    for k, row in enumerate(q):
        if np.isfinite(row).all():
            distance = np.linalg.norm(marker_positions(kin, row, data) - markers[k], axis=1)
            mean[k], squares[k] = np.nanmean(distance), np.nansum(distance**2)
    return mean, squares


def joint_rms_deg(q: np.ndarray, truth: np.ndarray, joints: np.ndarray) -> float:
    """RMS (degrees) of the joint-angle error over the fitted frames and ``joints``."""
    ok = np.isfinite(q).all(axis=1)
    return float(np.degrees(np.sqrt(np.mean((q[ok][:, joints] - truth[ok][:, joints]) ** 2))))


def score(
    case: Case,
    kin: Kinematics,
    q: np.ndarray,
    markers: np.ndarray,
    method: str,
    seconds: float | None,
    note: str = "",
    timed_frames: int | None = None,
) -> Result:
    """A table row: marker errors with our FK and, with ground truth, the joint RMS error."""
    errors, squares = frame_errors(kin, q, markers)
    fitted = int(np.isfinite(errors).sum())
    joints = Solver(kin, IKOptions(joint_set=JOINT_SET)).active[6:]
    rms = None
    if case.truth is not None and fitted:
        rms = joint_rms_deg(q, case.truth[: len(q)], joints)
    return Result(
        case.name,
        method,
        len(q),
        fitted,
        seconds,
        float(np.nanmean(errors)) * 1e3 if fitted else None,
        float(np.nanmax(errors)) * 1e3 if fitted else None,
        rms,
        note,
        timed_frames,
        objective_m2=float(np.nansum(squares)) if fitted else None,
    )


# --- methods --------------------------------------------------------------------------------


def run_solver(
    kin: Kinematics, markers: np.ndarray, rate_hz: float, solver: str, repeats: int
) -> tuple[np.ndarray, float, str]:
    """Configurations, fitting time (median of ``repeats`` runs) and work per frame of a
    MotionDB solver (lm: iterations; subplex: objective evaluations, capped by the options)."""
    options = IKOptions(solver=solver, joint_set=JOINT_SET)
    ik = Solver(kin, options)
    times = []
    fit = None
    for _ in range(repeats):
        start = CLOCK()
        fit = ik.fit(markers, rate_hz)
        times.append(CLOCK() - start)
    assert fit is not None
    work = fit.iterations[fit.fitted]
    if not work.size:
        note = "no frame fitted"
    elif solver == "subplex":
        note = (
            f"median {np.median(work):.0f} evaluations/frame "
            f"(cap {options.subplex_max_evaluations})"
        )
    else:
        note = f"{work.mean():.1f} iterations/frame"
    return fit.q, statistics.median(times), note


def _calibrate() -> tuple[Callable | None, str]:
    try:
        module = importlib.import_module("motiondb.recon.calibration")
    except ImportError as exc:
        return None, f"n/a: motiondb.recon.calibration not importable ({exc})"
    function = getattr(module, "calibrate", None)
    if function is None:
        return None, "n/a: motiondb.recon.calibration has no calibrate()"
    return function, ""


@dataclass
class CalibratedFit:
    """``lm`` on every frame of a case on a model calibrated to its subject."""

    kin: Kinematics
    markers: np.ndarray  # the case's markers in the calibrated model's order
    q: np.ndarray
    seconds: float  # fitting time, median of the repeats
    work: str
    calibration_s: float  # CPU time of the calibration


def fit_calibrated(case: Case, source: np.ndarray, rate_hz: float, repeats: int
                   ) -> CalibratedFit | str:
    """``lm`` on every frame of ``case`` on its subject's model calibrated by
    ``motiondb.recon.calibration.calibrate`` on ``source`` (markers in ``case.marker_set``'s
    order at ``rate_hz``), or why not."""
    calibrate, why = _calibrate()
    if calibrate is None:
        return why
    start = CLOCK()
    try:
        calibration = calibrate(case.kin.body, case.marker_set, source, rate_hz,
                                frames=CALIBRATION_FRAMES)
    except Exception as exc:  # a colleague's module in progress must not stop the benchmark
        return f"n/a: calibrate() failed: {exc!r}"[:200]
    took = CLOCK() - start
    kin = build(calibration.body, calibration.markers)
    markers = case.markers[:, [case.marker_set.labels.index(n) for n in kin.marker_names]]
    q, seconds, work = run_solver(kin, markers, case.rate_hz, "lm", repeats)
    return CalibratedFit(kin, markers, q, seconds, work, took)


def run_calibrated(case: Case, repeats: int) -> Result:
    """``lm`` on the model calibrated to the subject on the first half of the frames; the errors
    are those of the second half (out of sample: frames the calibration never saw)."""
    half = len(case.markers) // 2
    fit = fit_calibrated(case, case.markers[:half], case.rate_hz, repeats)
    if isinstance(fit, str):
        return Result(case.name, "lm+calib", note=fit)
    held_out = replace(case, markers=case.markers[half:],
                       truth=None if case.truth is None else case.truth[half:],
                       reference=None if case.reference is None else case.reference[half:])
    note = (
        f"{fit.work}; calibrated in {fit.calibration_s:.1f} CPU-s on {CALIBRATION_FRAMES} "
        f"frames of the first half; errors on the second half ({len(fit.q) - half} frames, held "
        "out) against the calibrated markers; time for all frames"
    )
    return score(held_out, fit.kin, fit.q[half:], fit.markers[half:], "lm+calib", fit.seconds,
                 note, timed_frames=len(fit.q))


def run_cross_motion(case: Case, repeats: int, height_scaled: Result) -> Result:
    """``lm`` on every frame of ``case`` on the model calibrated on another recording of the
    same subject (``case.other``): out of sample across motions; the note compares with
    ``height_scaled``, the ``lm`` row of the same frames on the height-scaled model."""
    if isinstance(case.other, str):
        return Result(case.name, CROSS_METHOD, note=case.other)
    source = case.other
    fit = fit_calibrated(case, source.markers, source.rate_hz, repeats)
    if isinstance(fit, str):
        return Result(case.name, CROSS_METHOD, note=fit)
    row = score(case, fit.kin, fit.q, fit.markers, CROSS_METHOD, fit.seconds)
    change = ""
    if row.mean_mm is not None and height_scaled.mean_mm:
        change = (f"; height-scaled (lm row) {height_scaled.mean_mm:.2f} mm on the same frames: "
                  f"{row.mean_mm / height_scaled.mean_mm - 1:+.0%}")
    row.note = (
        f"{fit.work}; calibrated in {fit.calibration_s:.1f} CPU-s on {CALIBRATION_FRAMES} frames "
        f"of {source.name.removeprefix('synthetic ')} (same subject, {len(source.markers)} "
        f"frames); every frame of this motion held out{change}"
    )
    return row


def read_mot(path: Path) -> tuple[list[str], np.ndarray, bool]:
    """Column labels, data rows and ``inDegrees`` of an OpenSim .mot/.sto file."""
    lines = path.read_text().splitlines()
    end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    degrees = any(line.strip().lower() == "indegrees=yes" for line in lines[:end])
    labels = lines[end + 1].split("\t")
    rows = [[float(v) for v in line.split()] for line in lines[end + 2 :] if line.strip()]
    return labels, np.array(rows, ndmin=2), degrees


def mot_to_q(kin: Kinematics, path: Path) -> np.ndarray:
    """Configurations (n, nq) from an OpenSim IK .mot of the :func:`to_osim` model."""
    labels, rows, degrees = read_mot(path)
    q = np.zeros((len(rows), kin.nq))
    for i, name in enumerate(kin.coordinate_names):
        values = rows[:, labels.index(name)]
        q[:, i] = np.radians(values) if degrees and i >= 3 else values
    return q


def _prepared_osim(text: str, free: set[str], defaults: dict[str, float]) -> str:
    """The exported model with coordinates outside ``free`` locked and root defaults set."""
    declaration, _, body = text.partition("\n")
    document = ET.fromstring(body)
    for coordinate in document.iter("Coordinate"):
        name = coordinate.get("name")
        if name not in free:
            coordinate.find("locked").text = "true"
        if name in defaults:
            coordinate.find("default_value").text = repr(defaults[name])
    return declaration + "\n" + ET.tostring(document, "unicode") + "\n"


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Send the process's file descriptor 1 to /dev/null (OpenSim prints model summaries)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def run_opensim(
    case: Case, workdir: Path, frames: int, accuracy: float = OPENSIM_ACCURACY
) -> Result:
    """OpenSim 4's InverseKinematicsTool on the exported model and a .trc of the first
    ``frames`` frames."""
    import opensim

    opensim.Logger.setLevelString("error")
    kin, markers = case.kin, case.markers[:frames]
    solver = Solver(kin, IKOptions(joint_set=JOINT_SET))
    free = {kin.coordinate_names[i] for i in solver.active}
    start = solver.initial_pose(markers[0], np.isfinite(markers[0]).all(axis=1))
    defaults = {} if start is None else dict(zip(kin.coordinate_names[:6], start[:6], strict=True))
    model_file = workdir / "model.osim"
    model_file.write_text(_prepared_osim(to_osim(kin.body, case.marker_set), free, defaults))
    seen = np.isfinite(markers).all(axis=2).any(axis=0)
    labels = [n for n, s in zip(kin.marker_names, seen, strict=True) if s]
    trc = workdir / "markers.trc"
    frames = np.arange(len(markers)) / case.rate_hz
    trc.write_text(to_trc(frames, labels, markers[:, seen], case.rate_hz, trc.name))
    tasks = opensim.IKTaskSet()
    for label in labels:
        task = opensim.IKMarkerTask()
        task.setName(label)
        task.setApply(True)
        task.setWeight(1.0)
        tasks.cloneAndAppend(task)

    def run(n: int, output: Path) -> float:
        tool = opensim.InverseKinematicsTool()
        tool.set_model_file(str(model_file))
        tool.set_marker_file(str(trc))
        tool.set_IKTaskSet(tasks)
        tool.set_accuracy(accuracy)
        tool.setStartTime(0.0)
        tool.setEndTime((n - 1) / case.rate_hz)
        tool.set_output_motion_file(str(output))
        tool.set_results_directory(str(workdir))
        tool.set_report_errors(False)
        with _quiet_stdout():
            began = CLOCK()
            ok = tool.run()
            took = CLOCK() - began
        if not ok:
            raise RuntimeError("InverseKinematicsTool.run() returned false")
        return took

    n = len(markers)
    setup = run(1, workdir / "one.mot")  # loading, initSystem, first frame
    total = run(n, workdir / "ik.mot")
    q = mot_to_q(kin, workdir / "ik.mot")
    if len(q) != n:
        raise RuntimeError(f"OpenSim wrote {len(q)} frames, expected {n}")
    return score(
        case,
        kin,
        q,
        markers,
        "opensim",
        total - setup,
        f"accuracy {accuracy:g}; rate over frames 2..{n} "
        f"(1-frame run, {setup:.2f} CPU-s, subtracted)",
        timed_frames=n - 1,
    )


def run_case(case: Case, args: argparse.Namespace, subplex: bool, report: Report) -> None:
    """Every method on one dataset; rows appended to ``report`` as they finish."""

    def add(row: Result) -> None:
        report.rows.append(row)
        fps = f"{row.fps:9.1f} frames/s" if row.fps else " " * 18
        mean = f"mean {row.mean_mm:6.2f} mm" if row.mean_mm is not None else row.note
        print(f"  {row.method:<15} {row.frames:4d} frames {fps}  {mean}", flush=True)

    print(
        f"{case.name}: {len(case.markers)} frames, {len(case.kin.marker_names)} markers", flush=True
    )
    report.notes.append(f"{case.name}: {case.note}")
    n = len(case.markers)

    def lm_on_first(count: int, why: str) -> None:
        if count < n:
            few = case.markers[:count]
            q, seconds, work = run_solver(case.kin, few, case.rate_hz, "lm", args.repeats)
            row = score(case, case.kin, q, few, "lm", seconds, f"first {count}: {why}; {work}")
            row.subset = True
            add(row)

    if subplex:
        few = case.markers[: args.subplex_frames]
        q, seconds, work = run_solver(case.kin, few, case.rate_hz, "subplex", 1)
        add(score(case, case.kin, q, few, "subplex", seconds, work))
        lm_on_first(len(few), "the subplex frames")
    q, seconds, work = run_solver(case.kin, case.markers, case.rate_hz, "lm", args.repeats)
    height_scaled = score(case, case.kin, q, case.markers, "lm", seconds, work)
    add(height_scaled)
    add(run_calibrated(case, args.repeats))
    add(run_cross_motion(case, args.repeats, height_scaled))
    if not args.no_opensim:
        count = min(args.opensim_frames, n)
        with tempfile.TemporaryDirectory(prefix="bench-osim-") as tmp:
            try:
                add(run_opensim(case, Path(tmp), count, args.opensim_accuracy))
            except Exception as exc:
                add(Result(case.name, "opensim", note=f"failed: {exc!r}"[:200]))
        lm_on_first(count, "the OpenSim frames")
    if case.reference is not None:
        add(
            score(
                case,
                case.kin,
                case.reference,
                case.markers,
                "mmmtools",
                None,
                "MMMTools' own joint angles",
            )
        )


# --- whole recordings -----------------------------------------------------------------------


@dataclass
class WholeFit:
    """``lm`` on every frame of a recording with one tracking warm start."""

    seconds: float
    fitted: int
    iterations: float  # mean LM iterations per fitted frame
    mean_mm: float  # mean over frames of the per-frame mean marker error
    p95_mm: float  # 95th percentile over frames of the per-frame mean marker error
    q: np.ndarray

    @property
    def fps(self) -> float:
        """Fitted frames per CPU-second."""
        return self.fitted / self.seconds


@dataclass
class WholeRow:
    """A whole recording fitted with the previous-pose warm start and with the prediction."""

    dataset: str
    frames: int
    speed: float  # 99th percentile of the markers' speed (m/s): how fast the motion is
    baseline: WholeFit
    predicted: WholeFit

    @property
    def max_dq_rad(self) -> float:
        """Largest joint-angle difference between the two fits (active joints, rad)."""
        return float(np.nanmax(np.abs(self.predicted.q - self.baseline.q)[:, 6:]))


def fit_whole(case: Case, warm_start: str, repeats: int) -> WholeFit:
    """``lm`` with ``warm_start`` on all of ``case``'s frames; time: median of ``repeats``."""
    ik = Solver(case.kin, IKOptions(joint_set=JOINT_SET, warm_start=warm_start))
    times = []
    for _ in range(repeats):
        start = CLOCK()
        fit = ik.fit(case.markers, case.rate_hz)
        times.append(CLOCK() - start)
    ok = fit.fitted
    return WholeFit(
        statistics.median(times),
        int(ok.sum()),
        float(fit.iterations[ok].mean()),
        float(np.mean(fit.mean_error_m[ok])) * 1e3,
        float(np.percentile(fit.mean_error_m[ok], 95)) * 1e3,
        np.where(ok[:, None], fit.q[:, ik.active], np.nan),
    )


def marker_speed(markers: np.ndarray, rate_hz: float) -> float:
    """99th percentile over markers and frames of the marker speed (m/s)."""
    speed = np.linalg.norm(np.diff(markers, axis=0), axis=2) * rate_hz
    return float(np.nanpercentile(speed, 99))


def whole_cases() -> list[Case | tuple[str, str]]:
    """Every frame of the real recordings (or a name and why it is missing)."""
    cases: list[Case | tuple[str, str]] = []
    for file, set_name in WHOLEBODY:
        case = _wholebody_case(file, set_name, sys.maxsize)
        cases.append(case if isinstance(case, Case) else (f"{Path(file).stem} ({set_name})", case))
    for file, name in KIT_WHOLE:
        case = _kit_case(sys.maxsize, file, name)
        cases.append(case if isinstance(case, Case) else (f"KIT {name}", case))
    return cases


def run_whole(repeats: int) -> tuple[list[WholeRow], list[str]]:
    """Both warm starts on every whole recording; rows and lines for missing data."""
    rows, missing = [], []
    for case in whole_cases():
        if not isinstance(case, Case):
            missing.append(f"- {case[0]}: {case[1]}")
            continue
        speed = marker_speed(case.markers, case.rate_hz)
        print(f"{case.name} (whole): {len(case.markers)} frames, p99 marker speed {speed:.2f} m/s",
              flush=True)
        Solver(case.kin).fit(case.markers[:3], case.rate_hz)  # kernels compiled or loaded
        baseline = fit_whole(case, "previous", repeats)
        predicted = fit_whole(case, "velocity", repeats)
        for label, run in (("previous", baseline), ("velocity", predicted)):
            print(f"  {label:<9} {run.fps:7.0f} frames/s  {run.iterations:5.2f} iterations/frame"
                  f"  mean {run.mean_mm:.3f} mm  p95 {run.p95_mm:.3f} mm", flush=True)
        rows.append(WholeRow(case.name, len(case.markers), speed, baseline, predicted))
    return rows, missing


def whole_table(rows: Sequence[WholeRow]) -> list[str]:
    """The whole-recording figures as a Markdown table, previous-pose warm start → prediction."""
    lines = [
        "| recording | frames | fitted | p99 marker speed (m/s) | frames/s | speed-up "
        "| iterations/frame | mean (mm) | p95 (mm) | max Δ joint (rad) |",
        "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|",
    ]
    for r in rows:
        b, p = r.baseline, r.predicted
        lines.append(
            f"| {r.dataset} | {r.frames} | {p.fitted} | {r.speed:.2f} "
            f"| {b.fps:.0f} → {p.fps:.0f} | {p.fps / b.fps:.2f}× "
            f"| {b.iterations:.2f} → {p.iterations:.2f} | {b.mean_mm:.3f} → {p.mean_mm:.3f} "
            f"| {b.p95_mm:.3f} → {p.p95_mm:.3f} | {r.max_dq_rad:.3f} |"
        )
    if rows:
        frames = sum(r.predicted.fitted for r in rows)
        before = frames / sum(r.baseline.seconds for r in rows)
        after = frames / sum(r.predicted.seconds for r in rows)
        lines.append(f"| all | {sum(r.frames for r in rows)} | {frames} | | {before:.0f} → "
                     f"{after:.0f} | {after / before:.2f}× | | | | |")
    return lines


def whole_targets(rows: Sequence[WholeRow]) -> tuple[list[str], bool]:
    """PASS/MISS lines of the whole-recording targets; whether all pass."""
    lines, passed = [], True
    for r in rows:
        change = r.predicted.mean_mm / r.baseline.mean_mm - 1.0
        for name, ok, measured in (
            (f"lm ≥ {TARGET_WHOLE_FPS:g} frames/s per core, whole {r.dataset}",
             r.predicted.fps >= TARGET_WHOLE_FPS, f"{r.predicted.fps:.0f} frames/s"),
            (f"mean marker error within {TARGET_WHOLE_ERROR:.0%} of the previous-pose warm start, "
             f"whole {r.dataset}", abs(change) <= TARGET_WHOLE_ERROR,
             f"{r.predicted.mean_mm:.3f} vs {r.baseline.mean_mm:.3f} mm ({change:+.2%})"),
        ):
            passed = passed and ok
            lines.append(f"| {name} | {measured} | {'PASS' if ok else 'MISS'} |")
    return lines, passed


# --- report ---------------------------------------------------------------------------------


def _number(value: float | None, digits: int) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def table(report: Report) -> list[str]:
    """The results as a Markdown table."""
    lines = [
        "| dataset | method | frames | fitted | frames/s | mean (mm) | worst frame (mm) "
        "| joint RMS (°) | note |",
        "|---|---|--:|--:|--:|--:|--:|--:|---|",
    ]
    for r in report.rows:
        lines.append(
            f"| {r.dataset} | {r.method} | {r.frames or '—'} | {r.fitted or '—'} "
            f"| {_number(r.fps, 1)} | {_number(r.mean_mm, 2)} | {_number(r.worst_mm, 2)} "
            f"| {_number(r.rms_deg, 3)} | {r.note} |"
        )
    return lines


def _pairs(report: Report, method: str) -> list[tuple[Result, Result]]:
    """(lm row, ``method`` row) per dataset where both ran on the same frames."""
    out = []
    for other in (r for r in report.rows if r.method == method and r.frames):
        lm = [
            r
            for r in report.rows
            if r.dataset == other.dataset and r.method == "lm" and r.frames == other.frames
        ]
        if lm:
            out.append((lm[0], other))
    return out


def targets(report: Report) -> tuple[list[str], bool]:
    """Ratios and PASS/MISS lines for the targets; whether all measured targets pass."""
    lines = ["| target | measured | result |", "|---|---|---|"]
    passed = True

    def check(name: str, ok: bool | None, measured: str) -> None:
        nonlocal passed
        verdict = "n/a" if ok is None else "PASS" if ok else "MISS"
        passed = passed and ok is not False
        lines.append(f"| {name} | {measured} | {verdict} |")

    full_lm = [r for r in report.rows if r.method == "lm" and r.fps and not r.subset]
    if full_lm:
        frames = sum(r.fitted for r in full_lm)
        rate = frames / sum(r.seconds for r in full_lm)
        slowest = min(full_lm, key=lambda r: r.fps)
        check(
            f"lm ≥ {TARGET_LM_FPS:g} frames/s per core (joint set `{JOINT_SET}`)",
            rate >= TARGET_LM_FPS,
            f"{rate:.0f} frames/s over {frames} frames of {len(full_lm)} datasets "
            f"(slowest {slowest.dataset}: {slowest.fps:.0f})",
        )
    else:
        check(f"lm ≥ {TARGET_LM_FPS:g} frames/s per core", None, "no lm run")

    for method, target in (("subplex", TARGET_SUBPLEX_RATIO), ("opensim", TARGET_OPENSIM_RATIO)):
        pairs = _pairs(report, method)
        if not pairs:
            check(f"lm ≥ {target:g}× {method} speed", None, f"no {method} run")
        for lm, other in pairs:
            name = f"lm ≥ {target:g}× {method} speed, {lm.dataset}"
            if not (lm.fps and other.fps):
                check(name, None, "no fitted frames")
                continue
            ratio = lm.fps / other.fps
            check(
                name,
                ratio >= target,
                f"{ratio:.1f}× ({lm.fps:.1f} vs {other.fps:.2f} frames/s, {lm.frames} frames)",
            )

    def compare(name: str, lm: Result, other: Result, strict: bool) -> None:
        if lm.mean_mm is None or other.mean_mm is None:
            check(name, None, "no fitted frames")
            return
        ok = lm.mean_mm < other.mean_mm if strict else lm.mean_mm <= other.mean_mm
        objective = ""
        if lm.objective_m2 is not None and other.objective_m2 is not None:
            objective = (f"; objective Σd² {lm.objective_m2 * 1e6:.0f} vs "
                         f"{other.objective_m2 * 1e6:.0f} mm²")
        check(name, ok, f"{lm.mean_mm:.2f} vs {other.mean_mm:.2f} mm ({lm.frames} frames"
                        f"{objective})")

    for lm, other in _pairs(report, "subplex"):
        compare(f"lm mean error ≤ subplex, {lm.dataset}", lm, other, strict=False)
    pairs = _pairs(report, "mmmtools")
    if not pairs:
        check("lm mean error < MMMTools' own fit (KIT)", None, "no KIT data")
    for lm, other in pairs:
        compare(f"lm mean error < MMMTools' own fit, {lm.dataset}", lm, other, strict=True)
    perturbed = {f"synthetic {motion}" for motion in CROSS_MOTION}  # not the lm model
    for lm in (r for r in full_lm if r.rms_deg is not None and r.dataset not in perturbed):
        check(
            f"lm joint RMS < {TARGET_RMS_DEG:g}° (≤ 1 mm noise), {lm.dataset}",
            lm.rms_deg < TARGET_RMS_DEG,
            f"{lm.rms_deg:.3f}°",
        )
    pairs = _pairs(report, CROSS_METHOD)
    name = (f"{CROSS_METHOD} mean error ≥ {TARGET_CROSS_REDUCTION:.0%} below the height-scaled "
            "model's (lm)")
    if not pairs:
        check(name, None, "no subject with another recording")
    for lm, cross in pairs:
        if lm.mean_mm is None or cross.mean_mm is None:
            check(f"{name}, {lm.dataset}", None, "no fitted frames")
            continue
        reduction = 1.0 - cross.mean_mm / lm.mean_mm
        check(f"{name}, {lm.dataset}", reduction >= TARGET_CROSS_REDUCTION,
              f"{cross.mean_mm:.2f} vs {lm.mean_mm:.2f} mm ({-reduction:+.0%}, {lm.frames} frames)")
    return lines, passed


def _environment(pinning: str) -> list[str]:
    import numpy
    import opensim

    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    coretype = os.environ.get("OPENBLAS_CORETYPE")
    return [
        f"- date: {datetime.now(UTC):%Y-%m-%d %H:%M} UTC; CPU: {cpu}; process {pinning}",
        f"- python {platform.python_version()}, numpy {numpy.__version__}, "
        f"pinocchio {pin.__version__}, opensim {opensim.GetVersionAndDate()}",
        f"- BLAS threads: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        + (
            f"OPENBLAS_CORETYPE={coretype} is set (slows numpy)"
            if coretype
            else "OPENBLAS_CORETYPE not set"
        ),
    ]


def _run_slices(args: argparse.Namespace, report: Report) -> None:
    """Every method on the first ``args.frames`` frames of every dataset."""
    with tempfile.TemporaryDirectory(prefix="bench-sample-") as tmp:
        cases: list[Case | tuple[str, str]] = list(_synthetic_cases(Path(tmp), args.frames))
        kit = _kit_case(args.frames)
        cases.append(replace(kit, other=_kit_other(KIT_FILE, KIT_MOTION)) if isinstance(kit, Case)
                     else (f"KIT {KIT_MOTION}", kit))
        for file, set_name in WHOLEBODY:
            case = _wholebody_case(file, set_name, args.frames)
            name = f"{Path(file).stem} ({set_name})"
            cases.append(case if isinstance(case, Case) else (name, case))
        groups_with_subplex: set[str] = set()
        for case in cases:
            if not isinstance(case, Case):
                report.rows.append(Result(case[0], "all", note=case[1]))
                print(f"{case[0]}: {case[1]}", flush=True)
                continue
            subplex = args.subplex_all or case.group not in groups_with_subplex
            groups_with_subplex.add(case.group)
            run_case(case, args, subplex, report)


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the IK benchmark; print the table, ratios and targets, and write them to a file."""
    parser = argparse.ArgumentParser(prog="python -m bench ik", description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=300, help="frames per dataset (default 300)")
    parser.add_argument(
        "--subplex-frames", type=int, default=20, help="frames fitted by subplex (default 20)"
    )
    parser.add_argument(
        "--subplex-all", action="store_true", help="run subplex on every dataset, not one per group"
    )
    parser.add_argument(
        "--opensim-frames", type=int, default=100, help="frames fitted by OpenSim (default 100)"
    )
    parser.add_argument(
        "--opensim-accuracy",
        type=float,
        default=OPENSIM_ACCURACY,
        help=f"InverseKinematicsTool accuracy (default {OPENSIM_ACCURACY:g})",
    )
    parser.add_argument("--repeats", type=int, default=3, help="lm timing runs (median)")
    parser.add_argument("--no-opensim", action="store_true", help="skip OpenSim")
    whole = parser.add_mutually_exclusive_group()
    whole.add_argument("--no-whole", action="store_true", help="skip the whole recordings")
    whole.add_argument(
        "--whole-only", action="store_true", help="only the whole recordings (warm starts)"
    )
    parser.add_argument("--strict", action="store_true", help="exit 1 when a target is missed")
    parser.add_argument("--out", type=Path, default=PROJECT_ROOT / "results" / "bench" / "ik.md")
    args = parser.parse_args(list(argv))

    began, began_cpu = time.perf_counter(), time.process_time()
    report = Report()
    whole_rows, whole_missing = ([], []) if args.no_whole else run_whole(args.repeats)
    if not args.whole_only:
        _run_slices(args, report)
    elapsed, elapsed_cpu = time.perf_counter() - began, time.process_time() - began_cpu

    text = [
        "# Inverse-kinematics benchmark",
        "",
        *_environment(pinning),
        f"- command: `{' '.join(['python -m bench ik', *argv])}`",
        f"- total run time {elapsed:.0f} s wall, {elapsed_cpu:.0f} s CPU; load average at the end "
        + " / ".join(f"{v:.1f}" for v in os.getloadavg())
        + " (1 / 5 / 15 min)",
    ]
    passed = True
    if not args.no_whole:
        lines, passed = whole_targets(whole_rows)
        text += [
            "",
            "## Whole recordings: warm start from the previous pose → predicted",
            "",
            *whole_table(whole_rows),
            *whole_missing,
            "",
            "| target | measured | result |",
            "|---|---|---|",
            *lines,
            "",
            "Every frame of each recording, lm (joint set "
            f"`{JOINT_SET}`), median of {args.repeats} runs per warm start; errors per frame "
            "(mean over the visible markers), then their mean and 95th percentile over frames.",
        ]
    if not args.whole_only:
        target_lines, slices_passed = targets(report)
        passed = passed and slices_passed
        text += [
            "",
            "## Slices: every method",
            "",
            *table(report),
            "",
            "## Targets (all measured in this run)",
            "",
            *target_lines,
            "",
            "## Datasets",
            "",
            *(f"- {note}" for note in report.notes),
            "",
            "Rates: fitted frames per CPU-second (= per core) of fitting alone, in one "
            "single-threaded process pinned to one core. lm rows: median of "
            f"{args.repeats} runs; lm rows marked 'first N' fit the same frames as subplex or "
            "OpenSim, for the ratios. OpenSim: InverseKinematicsTool.run() time of its frames "
            "minus a 1-frame run (model loading, initSystem and first assembly excluded); "
            f"coordinates outside joint set `{JOINT_SET}` locked; root default pose = lm's "
            "initial pelvis fit. Errors of every method from MotionDB's forward kinematics on "
            f"the same model. {CROSS_METHOD}: calibrated on {CALIBRATION_FRAMES} frames of "
            "another recording of the subject, every frame of this one scored; its calibration "
            "time is in the note, not in the rate. The joint RMS target is for the plain sample: "
            "the calibration sample's subject is not the height-scaled model lm fits.",
        ]
    print()
    print("\n".join(text))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(text) + "\n")
    print(f"\nresults written to {args.out}")
    return 1 if args.strict and not passed else 0
