"""Inverse dynamics against OpenSim's own ID tool: ``python -m bench dynamics``.

OpenSim's walking recording (``walking2.c3d``, two force plates, ``../shared/data/c3d/
forceplates/``) as a raw dataset with its own marker set (``tests/opensim_gait.py``), ingested,
reconstructed and analysed as the workflow does (``ingest_motion``, ``reconstruct_motion``,
``analyse``). Then OpenSim's InverseDynamicsTool on the same run:

- the model: the subject's model as reconstructed, exported by ``motiondb.formats.osim.to_osim``;
- the kinematics: our root pose and joint angles (``configurations``) smoothed by the analysis'
  own Savitzky–Golay filter (``dynamics.savgol_derivative``, derivative 0), one .mot in the
  model's coordinate names (metres, degrees), OpenSim's low-pass filter off; OpenSim
  differentiates them with its quintic splines (``GCVSpline``);
- the forces: what each foot received from ``assign_plates`` (the summed plate wrenches per
  frame) as an ExternalLoads file: force, centre of pressure and free moment in the lab frame.

Compared per coordinate over the frames the analysis uses (``root_residuals.is_measured``):
MotionDB as the analysis stage computes it (raw q, q̇ and q̈ by Savitzky–Golay), and MotionDB's
RNEA on OpenSim's kinematics (the smoothed q and the same splines' derivatives), which leaves
the dynamics alone. Writes ``results/bench/dynamics.md``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.ik import _environment, _quiet_stdout, read_mot
from motiondb.analysis import dynamics, mechanics
from motiondb.analysis.analyse import SubjectAnalysis, analyse, configurations
from motiondb.body.kinematics import Kinematics, build
from motiondb.files import write_atomic
from motiondb.formats.osim import to_osim
from motiondb.recon.calibration import subject_model
from motiondb.recon.ik import IKOptions
from motiondb.recon.reconstruct import reconstruct_motion
from motiondb.resources import PROJECT_ROOT, SHARED_DATA
from tests.opensim_gait import OPENSIM_GAIT, dataset, ingest

RECORDING = SHARED_DATA / "c3d" / "forceplates" / "walking2.c3d"
JOINTS = ("LHx", "LHy", "LHz", "RHx", "RHy", "RHz", "LKx", "RKx",
          "LAx", "LAy", "LAz", "RAx", "RAy", "RAz")
"""Hips (flexion x, rotation y, ab/adduction z), knees, ankles: the compared joint torques."""
RESIDUAL = ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")
"""The root residual wrench (force in N, moment about the pelvis origin in N·m, lab axes)."""
FEET = {body.name: body.segment for body in mechanics.CONTACT_BODIES
        if body.name in dynamics.FEET}
"""The feet the plates are applied to and their segments (the OpenSim bodies loaded)."""


@dataclass(frozen=True)
class Walking:
    """The recording as MotionDB analysed it: model, times (s), configurations (n, nq)."""

    kin: Kinematics
    rate_hz: float
    times: np.ndarray
    q: np.ndarray
    result: SubjectAnalysis


def analysed(workdir: Path) -> Walking:
    """Ingest, reconstruct (``ik`` defaults, height-scaled model) and analyse the recording."""
    ingested = ingest(dataset(workdir / "raw", RECORDING, OPENSIM_GAIT))
    manifest = ingested.manifest
    if not manifest.ok:
        raise RuntimeError(f"ingestion failed: {manifest.error}")
    produced, _, _ = reconstruct_motion(manifest, ingested.tables["markers"], IKOptions())
    tables = {**produced, "sensor_frames": ingested.tables["sensor_frames"]}
    _, (result,) = analyse(manifest, tables)
    (subject,) = manifest.subjects
    kin = build(subject_model(subject.height_m, subject.mass_kg,
                              produced["subject_calibration"], subject.id))
    times, q = configurations(produced["root_poses"], produced["joint_angles"], subject.id, kin)
    return Walking(kin, float(manifest.rate_hz), times, q, result)


def foot_loads(external: Sequence[dynamics.External], n: int) -> dict[str, np.ndarray]:
    """Per foot the summed wrench (n, 6; about the lab origin) of the plates applied to it."""
    loads = {foot: np.zeros((n, 6)) for foot in FEET}
    segments = {segment: foot for foot, segment in FEET.items()}
    for ext in external:
        for k, segment in enumerate(ext.segment):
            if segment is None:
                continue
            if segment not in segments:
                raise ValueError(f"{ext.name} acts on {segment}, not on a foot")
            loads[segments[segment]][k] += ext.wrench[k]
    return loads


def write_mot(path: Path, labels: Sequence[str], times: np.ndarray, values: np.ndarray,
              in_degrees: bool) -> None:
    """An OpenSim .mot/.sto: a ``time`` column (s) and ``values`` (n, len(labels))."""
    lines = [path.stem, "version=1", f"nRows={len(times)}", f"nColumns={len(labels) + 1}",
             f"inDegrees={'yes' if in_degrees else 'no'}", "endheader",
             "\t".join(["time", *labels])]
    lines += ["\t".join(f"{v:.12g}" for v in (t, *row)) for t, row in zip(times, values,
                                                                          strict=True)]
    path.write_text("\n".join(lines) + "\n")


def load_columns(loads: dict[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """External-loads columns per foot: force (N) ``<foot>_v[xyz]``, centre of pressure (m)
    ``<foot>_p[xyz]`` and free moment (N·m) ``<foot>_t[xyz]``, all in the lab frame; a foot
    without load has all of them 0."""
    labels, columns = [], []
    for foot, wrench in loads.items():
        cop = np.nan_to_num(dynamics.centre_of_pressure(wrench))
        free = wrench[:, 3:] - np.cross(cop, wrench[:, :3])
        for prefix, value in (("v", wrench[:, :3]), ("p", cop), ("t", free)):
            labels += [f"{foot}_{prefix}{a}" for a in "xyz"]
            columns.append(value)
    return labels, np.concatenate(columns, axis=1)


def opensim_id(workdir: Path, kin: Kinematics, times: np.ndarray, q: np.ndarray,
               loads: dict[str, np.ndarray]) -> tuple[np.ndarray, float]:
    """OpenSim's generalised forces (n, nq; N, N·m) in ``kin``'s coordinate order for the
    configurations ``q`` (n, nq) and the feet's ``loads``, and the tool's wall time (s)."""
    import opensim

    opensim.Logger.setLevelString("error")
    model = workdir / "model.osim"
    model.write_text(to_osim(kin.body))
    coordinates = workdir / "coordinates.mot"
    values = np.degrees(q)
    values[:, :3] = q[:, :3]  # root_x, root_y, root_z: translations (m)
    write_mot(coordinates, kin.coordinate_names, times, values, in_degrees=True)
    labels, columns = load_columns(loads)
    write_mot(workdir / "loads.mot", labels, times, columns, in_degrees=False)
    external = opensim.ExternalLoads()
    for foot, segment in FEET.items():
        force = opensim.ExternalForce()
        force.setName(foot)
        force.setAppliedToBodyName(segment)
        force.setForceExpressedInBodyName("ground")
        force.setPointExpressedInBodyName("ground")
        force.setForceIdentifier(f"{foot}_v")
        force.setPointIdentifier(f"{foot}_p")
        force.setTorqueIdentifier(f"{foot}_t")
        external.cloneAndAppend(force)
    external.setDataFileName(str(workdir / "loads.mot"))
    external.printToXML(str(workdir / "loads.xml"))
    tool = opensim.InverseDynamicsTool()
    tool.setModelFileName(str(model))
    tool.setCoordinatesFileName(str(coordinates))
    tool.setExternalLoadsFileName(str(workdir / "loads.xml"))
    tool.setLowpassCutoffFrequency(-1.0)  # no filter: the coordinates are already smoothed
    tool.setStartTime(float(times[0]))
    tool.setEndTime(float(times[-1]))
    tool.setResultsDir(str(workdir))
    tool.setOutputGenForceFileName("id.sto")
    began = time.perf_counter()
    with _quiet_stdout():
        ok = tool.run()
    took = time.perf_counter() - began
    if not ok:
        raise RuntimeError("InverseDynamicsTool.run() returned false")
    header, rows, _ = read_mot(workdir / "id.sto")
    if len(rows) != len(times) or not np.allclose(rows[:, 0], times):
        raise RuntimeError(f"OpenSim wrote {len(rows)} frames, expected {len(times)}")
    index = {name: i for i, name in enumerate(header)}
    out = np.column_stack([
        rows[:, index[f"{name}_{'force' if i < 3 else 'moment'}"]]
        for i, name in enumerate(kin.coordinate_names)])
    return out, took


def spline_derivatives(workdir: Path, labels: Sequence[str], times: np.ndarray,
                       q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q̇ and q̈ (n, nq) of ``q`` as the ID tool takes them: OpenSim's GCVSplineSet of degree 5
    (interpolating: error variance 0) through each coordinate, in radians."""
    import opensim

    path = workdir / "coordinates_rad.mot"
    write_mot(path, labels, times, q, in_degrees=False)
    splines = opensim.GCVSplineSet(5, opensim.Storage(str(path)))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    for j in range(q.shape[1]):
        for k, t in enumerate(times):
            qd[k, j] = splines.evaluate(j, 1, float(t))
            qdd[k, j] = splines.evaluate(j, 2, float(t))
    return qd, qdd


@dataclass(frozen=True)
class Row:
    """One compared quantity over the used frames: RMS of each estimate and of differences."""

    name: str
    unit: str
    motiondb_rms: float
    opensim_rms: float
    stage_diff_rms: float  # analysis stage − OpenSim
    rnea_diff_rms: float  # MotionDB's RNEA on OpenSim's kinematics − OpenSim


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


@dataclass(frozen=True)
class Comparison:
    """The compared rows, frames and timings of one run."""

    rows: tuple[Row, ...]
    frames_used: int
    frames_run: int
    rate_hz: float
    first_time_s: float
    last_time_s: float
    opensim_s: float
    motiondb_residual: dynamics.Summary


def compare(workdir: Path) -> Comparison:
    """Analyse the recording with MotionDB, run OpenSim's ID on the same run and compare."""
    walking = analysed(workdir)
    kin, q, result = walking.kin, walking.q, walking.result
    runs = mechanics.finite_runs(np.isfinite(q).all(axis=1))
    first, stop = max(runs, key=lambda run: run[1] - run[0])
    if result.measured[:first].any() or result.measured[stop:].any():
        raise RuntimeError("the analysis uses frames outside the longest fitted run")
    run = slice(first, stop)
    smooth = np.full_like(q, np.nan)
    smooth[run] = dynamics.savgol_derivative(mechanics.unwrap_root(q[run]), walking.rate_hz,
                                             dynamics.DEFAULT_OPTIONS.window_s, 0)
    loads = foot_loads(result.external, len(q))
    times = walking.times[run]
    tau_opensim = np.full((len(q), kin.nq), np.nan)
    tau_opensim[run], took = opensim_id(workdir, kin, times, smooth[run],
                                        {f: w[run] for f, w in loads.items()})
    qd, qdd = np.full_like(q, np.nan), np.full_like(q, np.nan)
    qd[run], qdd[run] = spline_derivatives(workdir, kin.coordinate_names, times, smooth[run])
    tau_rnea = dynamics.joint_torques(kin, smooth, qd, qdd, result.external)
    used = result.measured
    rows = []
    names = list(kin.coordinate_names)
    stage = dict(zip(result.torque_joints, result.torques_nm.T, strict=True))
    for joint in JOINTS:
        j = names.index(joint)
        ours, theirs, rnea = stage[joint][used], tau_opensim[used, j], tau_rnea[used, j]
        rows.append(Row(joint, "N·m", _rms(ours), _rms(theirs), _rms(ours - theirs),
                        _rms(rnea - theirs)))
    residual_opensim = dynamics.root_residuals(kin, smooth, tau_opensim)
    residual_rnea = dynamics.root_residuals(kin, smooth, tau_rnea)
    for i, name in enumerate(RESIDUAL):
        ours, theirs, rnea = result.residual[used, i], residual_opensim[used, i], \
            residual_rnea[used, i]
        rows.append(Row(f"residual {name[:2]}", "N" if i < 3 else "N·m", _rms(ours),
                        _rms(theirs), _rms(ours - theirs), _rms(rnea - theirs)))
    return Comparison(tuple(rows), int(used.sum()), stop - first, walking.rate_hz, float(times[0]),
                      float(times[-1]), took, result.summary)


def report(comparison: Comparison, pinning: str, seconds: float) -> list[str]:
    """Markdown lines of the comparison."""
    c = comparison
    s = c.motiondb_residual
    lines = [
        "## Inverse dynamics against OpenSim's ID tool (walking2.c3d)", "",
        *_environment(pinning),
        "- load average " + " ".join(f"{x:.1f}" for x in os.getloadavg()),
        f"- frames: {c.frames_used} used by the analysis (is_measured) of {c.frames_run} fitted "
        f"(one run, {c.first_time_s:.3f}–{c.last_time_s:.3f} s, {c.rate_hz:g} Hz); OpenSim's tool "
        f"{c.opensim_s:.1f} s, whole benchmark {seconds:.1f} s",
        f"- MotionDB's residual on those frames: {s.force_rms_n:.1f} N RMS "
        f"({s.force_rms_pct_weight:.1f} % of body weight), {s.moment_rms_nm:.1f} N·m", "",
        "| coordinate | RMS MotionDB | RMS OpenSim | stage − OpenSim: RMS (% of MotionDB's RMS) "
        "| MotionDB's RNEA on OpenSim's kinematics − OpenSim |",
        "|---|--:|--:|--:|--:|",
    ]
    for r in c.rows:
        lines.append(
            f"| {r.name} ({r.unit}) | {r.motiondb_rms:.2f} | {r.opensim_rms:.2f} "
            f"| {r.stage_diff_rms:.2f} ({100 * r.stage_diff_rms / r.motiondb_rms:.1f} %) "
            f"| {r.rnea_diff_rms:.2g} ({100 * r.rnea_diff_rms / r.motiondb_rms:.2g} %) |")
    return lines


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Print and write the comparison (0 also when the reference data is missing)."""
    parser = argparse.ArgumentParser(prog="python -m bench dynamics",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "dynamics.md")
    args = parser.parse_args(list(argv))
    if not RECORDING.exists():
        print(f"dynamics: {RECORDING} not found, skipped")
        return 0
    began = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        comparison = compare(Path(tmp))
    text = "\n".join(report(comparison, pinning, time.perf_counter() - began))
    print(text)
    write_atomic(args.out, text + "\n")
    return 0
