"""The IK benchmark's cross-motion row: calibrated on another recording of the subject."""

from __future__ import annotations

from pathlib import Path

from bench.ik import (
    CROSS_METHOD,
    KIT_FILE,
    KIT_MOTION,
    NO_OTHER,
    TARGET_CROSS_REDUCTION,
    Case,
    _calibration_cases,
    _kit_other,
    run_cross_motion,
    run_solver,
    score,
)


def test_a_calibration_on_another_motion_fits_this_one_far_better(tmp_path: Path) -> None:
    """The calibration sample's walk on the model calibrated on its reach, against the
    height-scaled model on the same frames (the issue's bar: ≥ 40 % lower)."""
    case = _calibration_cases(tmp_path, 100)[0]
    assert isinstance(case.other, Case)
    assert (case.name, case.other.name) == ("synthetic calib_walk_02", "synthetic calib_reach_01")
    q, seconds, work = run_solver(case.kin, case.markers, case.rate_hz, "lm", 1)
    height_scaled = score(case, case.kin, q, case.markers, "lm", seconds, work)
    cross = run_cross_motion(case, 1, height_scaled)
    assert (cross.method, cross.frames, cross.fitted) == (CROSS_METHOD, 100, 100)
    assert cross.mean_mm < (1 - TARGET_CROSS_REDUCTION) * height_scaled.mean_mm
    assert cross.mean_mm < 1.5 < 5 < height_scaled.mean_mm
    assert "calib_reach_01 (same subject" in cross.note


def test_the_kit_subjects_have_no_other_recording(shared_data: Path) -> None:
    """Cut and Pour are two subjects (1.68 m, 62 kg and 1.79 m, 78 kg): no cross-motion fit."""
    why = _kit_other(KIT_FILE, KIT_MOTION)
    assert isinstance(why, str) and why.startswith(NO_OTHER)
    assert "1.79 m, 78 kg" in why and "1.68 m, 62 kg" in why
