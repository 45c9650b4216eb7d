"""Subject calibration: recovery of known segment scales and marker shifts, and real KIT data."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from motiondb.body import kinematics
from motiondb.body.model import BodyModel, Marker, MarkerSet, load_marker_sets, load_model, scale
from motiondb.errors import MotionDBError
from motiondb.formats.mmm import read_mmm
from motiondb.recon.calibration import (
    GROUP_TABLE,
    Calibration,
    CalibrationOptions,
    calibrate,
    calibrated_model,
    scale_groups,
    select_frames,
)
from motiondb.recon.ik import IKOptions, Solver

HEIGHT_M, MASS_KG = 1.75, 72.0
TRUE_SCALES = {"thigh": 1.08, "shank": 0.94, "upper_arm": 1.05}
TRUE_SHIFTS_M = {  # marker displacements in the segment frame, 15 mm each
    "LKNE": (0.015, 0.0, 0.0),
    "RTIP": (0.0, -0.015, 0.0),
    "LUPA": (0.0, 0.0, 0.015),
    "RASI": (-0.010, 0.010, 0.005),
    "CLAV": (0.0, 0.015, 0.0),
}
NOISE_M = 0.0005
ISOLATED = IKOptions(reinit_gap_s=0.0)  # every frame solved on its own (random poses)


@dataclass(frozen=True)
class Synthetic:
    nominal: BodyModel
    kit: MarkerSet
    true_body: BodyModel
    true_markers: MarkerSet
    motion: np.ndarray  # frames offered for calibration (the last one with swapped labels)
    held_out: np.ndarray  # frames never seen by the calibration
    held_out_q: np.ndarray  # their true poses
    calibration: Calibration


def _local_m(body: BodyModel, markers: MarkerSet) -> dict[str, np.ndarray]:
    """Marker positions in their segment frames, in metres."""
    return {
        m.name: np.asarray(m.offset) * body.segment(m.segment).marker_scale
        for m in markers.markers
    }


def _random_poses(kin: kinematics.Kinematics, n: int, rng: np.random.Generator) -> np.ndarray:
    """Varied poses: the markers joint set uniform within its limits (capped at ±1 rad)."""
    active = Solver(kin).active[6:]
    lower = np.maximum(kin.lower[active], -1.0)
    upper = np.minimum(kin.upper[active], 1.0)
    q = np.tile(kin.neutral(), (n, 1))
    q[:, active] = rng.uniform(lower, upper, (n, active.size))
    q[:, :2] = rng.uniform(-1.0, 1.0, (n, 2))
    q[:, 3] = rng.uniform(-np.pi, np.pi, n)
    q[:, 4:6] = rng.uniform(-0.2, 0.2, (n, 2))
    return q


def _markers_of(kin: kinematics.Kinematics, q: np.ndarray) -> np.ndarray:
    return np.array([kinematics.marker_positions(kin, row) for row in q])


def _held_out_error(
    body: BodyModel, markers: MarkerSet, observed: np.ndarray, start: np.ndarray
) -> float:
    """Mean marker error of frame-by-frame IK started at the true poses (so that a local
    minimum of a cold start on a random pose does not blur the comparison of models)."""
    solver = Solver(kinematics.build(body, markers))
    errors = []
    for q0, frame in zip(start, observed, strict=True):
        visible = np.isfinite(frame).all(axis=1)
        q, _ = solver.solve_lm(q0, frame, visible, iterations=100)
        errors.append(np.linalg.norm(solver.chain.positions(q) - frame, axis=1).mean())
    return float(np.mean(errors))


@pytest.fixture(scope="module")
def synthetic() -> Synthetic:
    nominal = scale(load_model(), HEIGHT_M, MASS_KG)
    kit = load_marker_sets()["kit"]
    groups = scale_groups(nominal)
    factors = {s: TRUE_SCALES.get(g, 1.0) for g, members in groups.items() for s in members}
    true_body, _ = calibrated_model(nominal, kit, factors)
    true_markers = replace(kit, markers=tuple(
        Marker(m.name, m.segment, tuple(
            np.asarray(m.offset)
            + np.asarray(TRUE_SHIFTS_M.get(m.name, (0.0, 0.0, 0.0)))
            / true_body.segment(m.segment).marker_scale))
        for m in kit.markers))
    true_kin = kinematics.build(true_body, true_markers)
    rng = np.random.default_rng(7)
    q = _random_poses(true_kin, 50, rng)
    observed = _markers_of(true_kin, q) + rng.normal(0.0, NOISE_M, (len(q), len(kit.markers), 3))
    motion, held_out = observed[:31].copy(), observed[31:]
    motion[30] = _swap_legs(kit, motion[30])
    options = CalibrationOptions(ik=ISOLATED)
    cal = calibrate(nominal, kit, motion, 10.0, frames=20, options=options)
    return Synthetic(nominal, kit, true_body, true_markers, motion, held_out, q[31:], cal)


def _swap_legs(kit: MarkerSet, frame: np.ndarray) -> np.ndarray:
    """The frame with the labels of the left and right leg markers swapped."""
    labels = kit.labels
    swapped = frame.copy()
    for name in ("KNE", "THI", "TIP", "ANK", "HEE", "TOE", "MT1", "MT5"):
        left, right = labels.index("L" + name), labels.index("R" + name)
        swapped[[left, right]] = frame[[right, left]]
    return swapped


def test_synthetic_scale_factors_are_recovered(synthetic: Synthetic) -> None:
    cal = synthetic.calibration
    assert set(cal.scale_factors) == set(GROUP_TABLE)
    for group, factor in cal.scale_factors.items():
        assert factor == pytest.approx(TRUE_SCALES.get(group, 1.0), abs=0.02), group
    for segment in ("l_thigh", "r_thigh"):
        assert cal.segment_scales[segment] == cal.scale_factors["thigh"]
    assert cal.segment_scales["l_index_distal"] == cal.scale_factors["hand"]


def test_synthetic_marker_shifts_are_recovered(synthetic: Synthetic) -> None:
    cal = synthetic.calibration
    fitted = _local_m(cal.body, cal.markers)
    truth = _local_m(synthetic.true_body, synthetic.true_markers)
    nominal = _local_m(synthetic.nominal, synthetic.kit)
    for name, true_shift in TRUE_SHIFTS_M.items():
        assert np.linalg.norm(fitted[name] - truth[name]) < 0.005, name
        change = np.asarray(cal.offset_changes_m[name])  # on top of the segment's scaling
        assert np.linalg.norm(change - true_shift) < 0.005, name
        shift = np.asarray(cal.local_shift_m[name])
        assert shift == pytest.approx(fitted[name] - nominal[name], abs=1e-12)
    errors = [np.linalg.norm(fitted[n] - truth[n]) for n in truth]
    assert np.median(errors) < 0.003


def test_calibration_lowers_the_error_on_held_out_frames(synthetic: Synthetic) -> None:
    cal = synthetic.calibration
    frames, start = synthetic.held_out, synthetic.held_out_q
    before = _held_out_error(synthetic.nominal, synthetic.kit, frames, start)
    after = _held_out_error(cal.body, cal.markers, frames, start)
    truth = _held_out_error(synthetic.true_body, synthetic.true_markers, frames, start)
    print(f"synthetic held-out IK error: nominal {before * 1e3:.2f} mm, calibrated "
          f"{after * 1e3:.2f} mm, true model {truth * 1e3:.2f} mm")
    assert before > 0.005
    assert after < 0.3 * before
    assert after < truth + 0.0005
    assert cal.error_after_m < 0.3 * cal.error_before_m


def test_calibration_result_is_a_usable_model(synthetic: Synthetic) -> None:
    cal = synthetic.calibration
    assert cal.source == "motion"
    assert len(set(cal.frames)) == len(cal.frames) == len(cal.poses) >= 18
    assert all(0 <= k < len(synthetic.motion) for k in cal.frames)
    # the calibrated body is the reference model scaled with per-segment lengths
    lengths = {s.name: s.length * cal.segment_scales[s.name] for s in synthetic.nominal.segments}
    expected = scale(load_model(), HEIGHT_M, MASS_KG, segment_lengths=lengths)
    for got, want in zip(cal.body.segments, expected.segments, strict=True):
        assert got.origin == pytest.approx(want.origin, abs=1e-12)
        assert got.marker_scale == pytest.approx(want.marker_scale, abs=1e-12)
        assert got.length == pytest.approx(want.length, abs=1e-12)
    assert cal.body.height == HEIGHT_M and cal.body.mass == MASS_KG
    # offsets keep their semantics: offset × marker_scale = nominal placement scaled + δ
    for m, original in zip(cal.markers.markers, synthetic.kit.markers, strict=True):
        scaled = np.asarray(original.offset) * cal.body.segment(m.segment).marker_scale
        local = np.asarray(m.offset) * cal.body.segment(m.segment).marker_scale
        assert local - scaled == pytest.approx(cal.offset_changes_m[m.name], abs=1e-12)
        assert np.abs(cal.offset_changes_m[m.name]).max() <= 0.04 + 1e-12
    # kinematics.build and the IK solver use the result unchanged
    kin = kinematics.build(cal.body, cal.markers)
    data = synthetic.motion[list(cal.frames)]
    errors = [np.linalg.norm(kinematics.marker_positions(kin, q) - frame, axis=1).mean()
              for q, frame in zip(cal.poses, data, strict=True)]
    assert np.mean(errors) == pytest.approx(cal.error_after_m, rel=1e-9)


def test_identity_calibration_reproduces_the_model() -> None:
    kit = load_marker_sets()["kit"]
    reference = load_model()
    stretched = scale(reference, 1.62, 55.0, segment_lengths={"l_forearm": 0.26, "thorax": 0.36})
    for body in (scale(reference, 1.8, 80.0), stretched):
        same_body, same_markers = calibrated_model(body, kit, {})
        for got, want in zip(same_body.segments, body.segments, strict=True):
            assert got.origin == pytest.approx(want.origin, abs=1e-12)
            assert got.com == pytest.approx(want.com, abs=1e-12)
            assert got.mass == pytest.approx(want.mass, abs=1e-12)
            assert got.marker_scale == pytest.approx(want.marker_scale, abs=1e-12)
            assert got.principal_inertia() == pytest.approx(want.principal_inertia(), abs=1e-12)
        offsets = np.array([m.offset for m in same_markers.markers])
        assert offsets == pytest.approx(np.array([m.offset for m in kit.markers]), abs=1e-15)


def test_scale_groups_cover_the_model_symmetrically() -> None:
    body = load_model()
    groups = scale_groups(body)
    members = [s for g in groups.values() for s in g]
    assert sorted(members) == sorted(s.name for s in body.segments)  # each segment once
    assert set(groups["thigh"]) == {"l_thigh", "r_thigh"}
    assert {"l_midfoot", "r_toes"} <= set(groups["foot"])
    assert {"l_eye", "r_eye", "neck"} <= set(groups["head"])
    sided = scale_groups(body, symmetric=False)
    assert sided["l_thigh"] == ("l_thigh",) and sided["r_thigh"] == ("r_thigh",)
    assert "pelvis" in sided and "thigh" not in sided
    assert "r_little_distal" in sided["r_hand"]
    assert set(sided["head"]) == set(groups["head"])
    assert len(sided) == 3 + 2 * 7


def test_asymmetric_groups_follow_one_sided_changes() -> None:
    nominal = scale(load_model(), HEIGHT_M, MASS_KG)
    kit = load_marker_sets()["kit"]
    subject, _ = calibrated_model(nominal, kit, {"l_thigh": 1.08, "l_forearm": 0.93})
    kin = kinematics.build(subject, kit)
    rng = np.random.default_rng(11)
    q = _random_poses(kin, 12, rng)
    observed = _markers_of(kin, q) + rng.normal(0.0, NOISE_M, (len(q), len(kit.markers), 3))
    options = CalibrationOptions(symmetric=False, fit_offsets=False, ik=ISOLATED)
    cal = calibrate(nominal, kit, observed, 10.0, frames=12, options=options)
    truth = {"l_thigh": 1.08, "l_forearm": 0.93}
    for group, factor in cal.scale_factors.items():
        assert factor == pytest.approx(truth.get(group, 1.0), abs=0.01), group
    assert cal.offset_changes_m["LKNE"] == (0.0, 0.0, 0.0)
    assert cal.error_after_m < 0.001


def test_frames_with_swapped_labels_are_left_out(synthetic: Synthetic) -> None:
    kin = kinematics.build(synthetic.nominal, synthetic.kit)
    offered = select_frames(kin, synthetic.motion, 20, 10.0, CalibrationOptions(ik=ISOLATED))
    assert 30 in offered  # far from every other pose, so the selection picks it ...
    assert 30 not in synthetic.calibration.frames  # ... and its IK error rules it out
    assert len(synthetic.calibration.frames) == 19


def test_frame_selection_prefers_visible_and_varied_frames() -> None:
    nominal = scale(load_model(), HEIGHT_M, MASS_KG)
    kit = load_marker_sets()["kit"]
    kin = kinematics.build(nominal, kit)
    rng = np.random.default_rng(3)
    distinct = _random_poses(kin, 6, rng)
    q = np.repeat(distinct, 5, axis=0)  # 6 poses held for 5 frames each
    observed = _markers_of(kin, q) + rng.normal(0.0, NOISE_M, (len(q), len(kit.markers), 3))
    observed[5:10, :20] = np.nan  # the second pose is poorly visible
    chosen = select_frames(kin, observed, 5, 100.0)
    assert list(chosen) == sorted(chosen)
    assert not any(5 <= k < 10 for k in chosen)
    assert len({k // 5 for k in chosen}) == 5  # one frame of each visible pose
    assert np.array_equal(chosen, select_frames(kin, observed, 5, 100.0))


def test_static_trial_is_used_when_given() -> None:
    nominal = scale(load_model(), HEIGHT_M, MASS_KG)
    kit = load_marker_sets()["kit"]
    shift = {"LKNE": (0.02, 0.0, 0.0), "RASI": (0.0, 0.02, 0.0)}
    subject = replace(kit, markers=tuple(
        Marker(m.name, m.segment, tuple(np.asarray(m.offset) + np.asarray(
            shift.get(m.name, (0.0, 0.0, 0.0))) / nominal.segment(m.segment).marker_scale))
        for m in kit.markers))
    kin = kinematics.build(nominal, subject)
    rng = np.random.default_rng(5)
    q = np.tile(kin.neutral(), (8, 1))
    q[:, 0] = 0.4
    q[:, 6:] += rng.normal(0.0, 0.01, (8, kin.nq - 6))  # standing still, slight sway
    q = np.clip(q, kin.lower, kin.upper)
    static = _markers_of(kin, q) + rng.normal(0.0, NOISE_M, (8, len(kit.markers), 3))
    motion = np.full((3, len(kit.markers), 3), np.nan)  # unusable: the static trial is taken
    cal = calibrate(nominal, kit, motion, 100.0, frames=4, static=static)
    assert cal.source == "static"
    assert len(cal.frames) == 4 and max(cal.frames) < len(static)
    assert cal.error_after_m < 0.5 * cal.error_before_m
    fitted = _local_m(cal.body, cal.markers)
    truth = _local_m(nominal, subject)
    for name, moved in shift.items():  # one pose: partly absorbed by joint angles and scales
        assert np.linalg.norm(fitted[name] - truth[name]) < 0.4 * np.linalg.norm(moved), name
    assert np.median([np.linalg.norm(fitted[n] - truth[n]) for n in truth]) < 0.002


def test_options_and_inputs_are_checked() -> None:
    nominal = scale(load_model(), HEIGHT_M, MASS_KG)
    kit = load_marker_sets()["kit"]
    with pytest.raises(MotionDBError, match="shape"):
        calibrate(nominal, kit, np.zeros((4, 10, 3)), 100.0)
    with pytest.raises(MotionDBError, match="unknown segments"):
        calibrate(nominal, kit, np.zeros((4, len(kit.markers), 3)), 100.0,
                  options=CalibrationOptions(groups={"thigh": ("l_femur",)}))
    with pytest.raises(MotionDBError, match="no frame"):
        calibrate(nominal, kit, np.full((4, len(kit.markers), 3), np.nan), 100.0)


def test_real_kit_calibration_lowers_error_on_unseen_frames(shared_data: Path) -> None:
    path = shared_data / "mmm/kit-bimanual/Cut_files_motions_3021_Cut1_c_0_05cm_03.xml"
    motion = next(m for m in read_mmm(path) if m.name == "true_1723")
    kit = load_marker_sets()["kit"]
    observed = motion.markers_m[:, [motion.marker_names.index(n) for n in kit.labels]]
    body = scale(load_model(), motion.height_m, motion.mass_kg)
    cal = calibrate(body, kit, observed, 10.0, frames=20)
    unseen = np.setdiff1d(np.arange(len(observed)), cal.frames)
    assert len(unseen) == len(observed) - 20
    results = {}
    for label, (b, m) in {"uncalibrated": (body, kit),
                          "calibrated": (cal.body, cal.markers)}.items():
        fit = Solver(kinematics.build(b, m)).fit(observed, 10.0)
        assert fit.fitted.all()
        results[label] = float(np.mean(fit.mean_error_m[unseen]))
    print(f"KIT true_1723: IK error on {len(unseen)} unseen frames "
          f"{results['uncalibrated'] * 1e3:.1f} mm -> {results['calibrated'] * 1e3:.1f} mm; "
          f"calibration frames {cal.error_before_m * 1e3:.1f} -> {cal.error_after_m * 1e3:.1f} mm;"
          f" scales {({g: round(f, 3) for g, f in cal.scale_factors.items()})}")
    assert results["uncalibrated"] > 0.025  # the lm solver's about 32 mm
    assert results["calibrated"] < 0.01
    assert results["calibrated"] < 0.5 * results["uncalibrated"]
    assert cal.error_after_m < 0.5 * cal.error_before_m
    low, high = CalibrationOptions().scale_bounds
    assert all(low <= f <= high for f in cal.scale_factors.values())
