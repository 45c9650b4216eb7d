"""Joint angles of real KIT recordings against MMMTools' own fits of the same frames."""

from __future__ import annotations

import pytest

from bench.agreement import agreement, uniform
from bench.ik import KIT_WHOLE, _kit_case


@pytest.fixture(scope="module")
def fits(shared_data):
    """Per recording: (all marker weights 1, the KIT set's weights)."""
    found = {}
    for file, name in KIT_WHOLE:
        case = _kit_case(10 ** 9, file, name)
        if isinstance(case, str):
            pytest.skip(case)
        found[name] = (agreement(case, uniform(case.marker_set)),
                       agreement(case, case.marker_set))
    return found


def test_the_right_leg_follows_mmmtools_once_the_wand_markers_weigh_less(fits) -> None:
    base, ours = fits["true_1480"]
    # at full weight the thigh marker's placement turns the hip and straightens the knee
    assert base.rms_deg["RHz"] > 30 and base.rms_deg["RKx"] > 10
    for base, ours in fits.values():
        assert ours.rms_deg["RKx"] < 5 and ours.rms_deg["LKx"] < 7
        assert ours.rms_deg["RHz"] < 8 and ours.rms_deg["RAz"] < 8
        assert ours.mean_error_mm <= base.mean_error_mm + 0.5


def test_series_joints_agree_in_their_sum(fits) -> None:
    for _, ours in fits.values():
        for pair in ("BPx+BTx", "BPy+BTy", "BPz+BTz", "BLNz+BUNz"):
            assert ours.rms_deg[pair] < 10, pair
