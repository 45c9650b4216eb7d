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
    Report,
    Result,
    _calibration_cases,
    _kit_other,
    run_cross_motion,
    run_solver,
    score,
    targets,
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


def test_targets_hold_the_cross_motion_row_to_the_height_scaled_one() -> None:
    def row(dataset: str, method: str, mean_mm: float, rms_deg: float | None = None) -> Result:
        return Result(dataset, method, 300, 300, 0.1, mean_mm, mean_mm, rms_deg)

    report = Report([row("synthetic calib_walk_02", "lm", 7.12, 3.0),
                     row("synthetic calib_walk_02", CROSS_METHOD, 0.75),
                     row("synthetic calib_reach_03", "lm", 2.0, 3.0),
                     row("synthetic calib_reach_03", CROSS_METHOD, 1.5)])
    lines, passed = targets(report)
    cross = [line for line in lines if line.startswith(f"| {CROSS_METHOD}")]
    assert cross[0].endswith("(-89%, 300 frames) | PASS |")
    assert cross[1].endswith("(-25%, 300 frames) | MISS |") and not passed
    # the calibration sample's subject is not the model lm fits: no joint RMS target there
    assert not any("joint RMS" in line for line in lines)
