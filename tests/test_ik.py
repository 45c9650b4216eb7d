"""Marker-based inverse kinematics: ground-truth recovery, limits, gaps, solvers, real data."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from motiondb.body.kinematics import build, marker_positions
from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.errors import MotionDBError
from motiondb.formats import c3d
from motiondb.formats.mmm import read_mmm
from motiondb.recon.ik import IKOptions, Solver, rigid_fit
from motiondb.sample import synthetic
from motiondb.sample.writer import subject_kinematics


def _truth(raw: Path, motion: str, subject: str) -> np.ndarray:
    table = pq.read_table(raw / "ground_truth" / motion / "joint_angles.parquet").to_pandas()
    kin = subject_kinematics(subject)
    return table[table.subject == subject][list(kin.coordinate_names)].to_numpy()


def _joint_rms_deg(solver: Solver, fitted: np.ndarray, truth: np.ndarray) -> float:
    joints = solver.active[6:]
    ok = np.isfinite(fitted[:, 0])
    return float(np.degrees(np.sqrt(np.mean((fitted[ok][:, joints] - truth[ok][:, joints])
                                            ** 2))))


def test_noise_free_markers_give_back_the_true_pose(sample_dataset: Path) -> None:
    kin = subject_kinematics("s02")
    truth = _truth(sample_dataset, "walk_medium_forceplates", "s02")[150:200]
    markers = synthetic.markers_of(kin, truth)
    solver = Solver(kin)
    fit = solver.fit(markers, 100.0)
    assert fit.fitted.all()
    assert np.nanmax(fit.mean_error_m) < 1e-4
    assert np.abs(fit.q[:, :3] - truth[:, :3]).max() < 1e-3
    assert _joint_rms_deg(solver, fit.q, truth) < 0.5


@pytest.mark.parametrize(("motion", "subject", "limit_deg"),
                         [("walk_slow", "s01", 1.0), ("run_forward", "s03", 1.0),
                          ("pour_cup", "s02", 1.0)])
def test_noisy_sample_recovers_joint_angles(sample_dataset: Path, motion: str, subject: str,
                                            limit_deg: float) -> None:
    """0.5 mm marker noise: joint-angle RMS error below 1° over the markers' joint set."""
    recording = c3d.read_c3d(sample_dataset / "motions" / motion / f"{motion}.c3d")
    kin = subject_kinematics(subject)
    columns = [recording.labels.index(n) for n in kin.marker_names]
    solver = Solver(kin)
    fit = solver.fit(recording.markers[:, columns], recording.rate_hz)
    truth = _truth(sample_dataset, motion, subject)
    assert fit.fitted.all()
    assert np.nanmean(fit.mean_error_m) < 0.001
    assert _joint_rms_deg(solver, fit.q, truth) < limit_deg
    q = fit.q[:, solver.active]
    assert np.all(q >= solver.lower - 1e-12) and np.all(q <= solver.upper + 1e-12)


def test_gaps_and_dropout_are_handled(sample_dataset: Path) -> None:
    recording = c3d.read_c3d(sample_dataset / "motions" / "walk_gaps_noise"
                             / "walk_gaps_noise.c3d")
    kin = subject_kinematics("s03")
    columns = [recording.labels.index(n) for n in kin.marker_names]
    solver = Solver(kin)
    fit = solver.fit(recording.markers[:, columns], recording.rate_hz)
    dropout = slice(380, 410)  # every marker missing from 3.8 s to 4.1 s
    assert not fit.fitted[dropout].any()
    assert fit.fitted[:380].all() and fit.fitted[410:].all()
    truth = _truth(sample_dataset, "walk_gaps_noise", "s03")
    assert _joint_rms_deg(solver, fit.q, truth) < 2.0  # 1.5 mm noise and long marker gaps
    after = slice(410, 420)  # re-initialised from the pelvis after the dropout
    assert np.abs(fit.q[after, :3] - truth[after, :3]).max() < 0.01
    assert (fit.markers_used[100:200] < 53).any()


def test_warm_start_equals_cold_start_on_a_static_pose() -> None:
    kin = build(scale(load_model(), 1.7, 65.0), load_marker_sets()["kit"])
    rng = np.random.default_rng(5)
    solver = Solver(kin)
    q = kin.neutral()
    q[solver.active[6:]] = np.clip(rng.normal(0, 0.2, solver.active.size - 6),
                                   solver.lower[6:], solver.upper[6:])
    markers = np.repeat(marker_positions(kin, q)[None], 5, axis=0)
    fit = solver.fit(markers, 100.0)
    cold, _ = solver.solve_frame(markers[0], np.ones(53, bool), None)
    for k in range(5):  # the same solution to within the solver's tolerance (0.1°, 0.1 mm)
        assert np.abs(fit.q[k, 6:] - cold[6:]).max() < np.radians(0.1)
        assert np.abs(fit.q[k, :3] - cold[:3]).max() < 1e-4
    assert np.nanmax(fit.mean_error_m) < 5e-5  # the weak joint prior costs a few µm


def test_joint_limits_hold_when_markers_ask_for_more() -> None:
    kin = build(scale(load_model(), 1.8, 80.0), load_marker_sets()["kit"])
    solver = Solver(kin)
    q = kin.neutral()
    index = {n: i for i, n in enumerate(kin.coordinate_names)}
    q[index["LKx"]] = 0.4  # hyperextended knee: beyond the [−130°, 0°] limit
    markers = marker_positions(kin, q)[None]
    fit = solver.fit(markers, 100.0)
    assert fit.q[0, index["LKx"]] == pytest.approx(0.0, abs=1e-12)
    assert np.all(fit.q[0, solver.active] <= solver.upper + 1e-12)


def test_subplex_reference_solver_agrees_on_a_few_frames(sample_dataset: Path) -> None:
    kin = subject_kinematics("s01")
    truth = _truth(sample_dataset, "walk_slow", "s01")[200:203]
    markers = synthetic.markers_of(kin, truth)
    lm = Solver(kin).fit(markers, 100.0)
    subplex = Solver(kin, IKOptions(solver="subplex")).fit(markers, 100.0)
    assert subplex.fitted.all()
    assert np.nanmax(subplex.mean_error_m) < 0.002  # noise-free: subplex tracks within 2 mm
    assert np.nanmean(lm.mean_error_m) <= np.nanmean(subplex.mean_error_m) + 1e-6


def test_unknown_solver_and_wrong_marker_count_are_errors() -> None:
    kin = subject_kinematics("s01")
    with pytest.raises(MotionDBError, match="unknown IK solver"):
        Solver(kin, IKOptions(solver="magic"))
    with pytest.raises(MotionDBError, match="marker columns"):
        Solver(kin).fit(np.zeros((2, 10, 3)), 100.0)


def test_rigid_fit_recovers_a_known_pose() -> None:
    rng = np.random.default_rng(3)
    local = rng.normal(0, 0.1, (5, 3))
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                         [0, 0, 1]])
    translation = np.array([0.3, -1.0, 0.8])
    found_r, found_t = rigid_fit(local, local @ rotation.T + translation)
    assert found_r == pytest.approx(rotation, abs=1e-12)
    assert found_t == pytest.approx(translation, abs=1e-12)


@pytest.mark.parametrize("stem", ["Cut_files_motions_3021_Cut1_c_0_05cm_03",
                                  "Pour_files_motions_2967_Pour1_cs_ms_0_20l_04"])
def test_real_kit_markers_refit_better_than_mmmtools(shared_data: Path, stem: str) -> None:
    motion = next(m for m in read_mmm(shared_data / f"mmm/kit-bimanual/{stem}.xml")
                  if m.name.startswith("true_") and m.joint_names)
    kin = build(scale(load_model(), motion.height_m, motion.mass_kg), load_marker_sets()["kit"])
    markers = motion.markers_m[:, [motion.marker_names.index(n) for n in kin.marker_names]]
    fit = Solver(kin).fit(markers, 10.0)
    index = {n: i for i, n in enumerate(kin.coordinate_names)}
    theirs = []
    for k in range(len(markers)):
        q = np.zeros(kin.nq)
        q[:3] = motion.root_position_m[k]
        roll, pitch, yaw = motion.root_rpy_rad[k]
        q[3:6] = (yaw, pitch, roll)
        for name, value in zip(motion.joint_names, motion.joint_angles_rad[k], strict=True):
            q[index[name]] = value
        theirs.append(np.nanmean(np.linalg.norm(marker_positions(kin, q) - markers[k], axis=1)))
    assert fit.fitted.all()
    ours = np.nanmean(fit.mean_error_m)
    assert ours < np.mean(theirs) - 0.003  # MMMTools' own fit: about 38 mm
    assert ours < 0.035  # regression threshold of the lm solver on real KIT data


def test_fit_command_on_c3d_and_mmm_xml(sample_dataset: Path, tmp_path: Path, capsys) -> None:
    from motiondb.cli import main

    c3d_file = sample_dataset / "motions" / "walk_slow" / "walk_slow.c3d"
    out = tmp_path / "walk.xml"
    assert main(["fit", str(c3d_file), "--height", "1.62", "--mass", "55", "--out", str(out),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["marker_set"] == "kit" and report["frames_fitted"] == 500
    assert report["mean_error_mm"] < 1.0
    written = read_mmm(out)[0]
    assert written.joint_angles_rad.shape == (500, 98)
    assert main(["fit", str(out), "--height", "1.62", "--mass", "55", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["mean_error_mm"] < 1.0  # the written observed markers fit the same way
    assert main(["fit", str(tmp_path / "missing.c3d"), "--height", "1.6", "--mass", "50"]) == 2


def _fast_motion(kin, solver: Solver, frames: int, rate_hz: float) -> np.ndarray:
    """A fast synthetic motion: every joint swings at 2 Hz over half its range, the root runs
    at 3 m/s and turns at 1 turn/s."""
    t = np.arange(frames)[:, None] / rate_hz
    lower, upper = np.maximum(solver.lower[6:], -1.5), np.minimum(solver.upper[6:], 1.5)
    phase = np.linspace(0.0, 2 * np.pi, lower.size, endpoint=False)
    q = np.tile(kin.neutral(), (frames, 1))
    q[:, solver.active[6:]] = (lower + upper) / 2 + (upper - lower) / 4 * np.sin(
        2 * np.pi * 2.0 * t + phase)
    q[:, 0] = 3.0 * t[:, 0]
    q[:, 2] = 1.0
    q[:, 3] = 2 * np.pi * t[:, 0]
    return q


@pytest.mark.parametrize("height_m", [1.7, 1.8])  # the markers' subject is 1.7 m
def test_predicted_warm_start_cuts_iterations_and_keeps_the_error(height_m: float) -> None:
    """Velocity prediction and carried damping against the previous pose, on a fast
    motion with 0.5 mm noise; on a model 6 % too tall the residuals are large (real data).
    Every marker at weight 1: the warm start, not the set's weighting, is under test."""
    kit = load_marker_sets()["kit"]
    marker_set = replace(kit, markers=tuple(replace(m, weight=1.0) for m in kit.markers))
    truth_kin = build(scale(load_model(), 1.7, 65.0), marker_set)
    kin = build(scale(load_model(), height_m, 65.0), marker_set)
    truth = _fast_motion(truth_kin, Solver(truth_kin), 60, 100.0)
    rng = np.random.default_rng(3)
    markers = synthetic.markers_of(truth_kin, truth) + rng.normal(0, 5e-4, (60, 53, 3))
    fits = {w: Solver(kin, IKOptions(warm_start=w)).fit(markers, 100.0)
            for w in ("previous", "velocity")}
    before, after = fits["previous"], fits["velocity"]
    assert before.fitted.all() and after.fitted.all()
    tracked = slice(2, None)  # frame 0 is a cold start, frame 1 has no velocity yet
    assert after.iterations[tracked].mean() < 0.85 * before.iterations[tracked].mean()
    mean_before, mean_after = np.mean(before.mean_error_m), np.mean(after.mean_error_m)
    assert mean_after < mean_before * 1.01
    if height_m == 1.7:
        assert mean_after < 1e-3
    with pytest.raises(MotionDBError, match="unknown IK warm start"):
        Solver(kin, IKOptions(warm_start="magic"))
