"""Marker sets on the MMM model (KIT, Plug-in Gait, CMU/HDM05) checked against real recordings."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from motiondb.body.kinematics import build, marker_positions
from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.formats import c3d
from motiondb.recon.ik import Solver

SETS = load_marker_sets()
# Recording → (marker set, label prefix, height m). Test.vsk gives 1.679 m for the Vicon subject;
# the other heights are estimates (see the marker-set headers). The offsets were fitted on
# Static_trial, the tennis serve, HDM05 and 135_02; Movement_trial is a trial not used for it.
RECORDINGS = {
    "Movement_trial.c3d": ("plugin_gait", "", 1.679),
    "kinematics_tennis_serve.c3d": ("plugin_gait", "Derrick", 1.75),
    "HDM_bd_05-01_01_120.c3d": ("cmu", "Bastian", 1.80),
    "135_02.c3d": ("cmu", "male", 1.80),
}
# Rigid clusters whose spacing is anatomical (bony landmarks of one segment).
CLUSTERS = {
    "plugin_gait": [("LFHD", "RFHD", "LBHD", "RBHD"), ("LASI", "RASI", "LPSI", "RPSI")],
    "cmu": [("LFHD", "RFHD", "LBHD", "RBHD"), ("LFWT", "RFWT", "LBWT", "RBWT")],
}


def _observed(shared: Path, name: str) -> tuple[np.ndarray, float, str, float]:
    marker_set, prefix, height = RECORDINGS[name]
    recording = c3d.read_c3d(shared / "c3d" / "wholebody" / name)
    markers = np.full((recording.n_frames, len(SETS[marker_set].labels), 3), np.nan)
    for j, label in enumerate(SETS[marker_set].labels):
        hits = [i for i, (p, lab) in enumerate(zip(recording.prefixes, recording.labels,
                                                    strict=True)) if lab == label and p == prefix]
        if hits:
            markers[:, j] = recording.markers[:, hits[0]]
    return markers, recording.rate_hz, marker_set, height


def test_sizes_and_segments() -> None:
    assert {name: len(s.markers) for name, s in SETS.items()} == {
        "kit": 53, "plugin_gait": 39, "cmu": 41}
    segments = {s.name for s in load_model().segments}
    for marker_set in SETS.values():
        assert {m.segment for m in marker_set.markers} <= segments
        by_name = {m.name: m for m in marker_set.markers}
        for name, marker in by_name.items():  # left and right markers sit on mirrored segments
            if name[0] == "L" and "R" + name[1:] in by_name:
                mirror = by_name["R" + name[1:]].segment
                assert marker.segment.replace("l_", "r_", 1) == mirror


@pytest.mark.parametrize(("name", "prefix"), [("135_02.c3d", "male"),
                                              ("HDM_bd_05-01_01_120.c3d", "Bastian"),
                                              ("kinematics_tennis_serve.c3d", "Derrick")])
def test_labels_are_those_of_the_real_files(shared_data: Path, name: str, prefix: str) -> None:
    recording = c3d.read_c3d(shared_data / "c3d" / "wholebody" / name)
    labels = {lab for p, lab in zip(recording.prefixes, recording.labels, strict=True)
              if p == prefix}
    assert labels == set(SETS[RECORDINGS[name][0]].labels)


@pytest.mark.parametrize("name", sorted(RECORDINGS))
def test_inverse_kinematics_on_real_recordings(shared_data: Path, name: str) -> None:
    """Placements consistent with real subjects: median marker residual of the lm IK below 30 mm
    on 30 frames spread over the recording (MMMTools' own KIT fit: about 36 mm)."""
    markers, rate, marker_set, height = _observed(shared_data, name)
    step = max(1, len(markers) // 30)
    frames = markers[step // 3 :: step][:30]
    fit = Solver(build(scale(load_model(), height, 70.0), SETS[marker_set])).fit(frames,
                                                                              rate / step)
    assert fit.fitted.all()
    assert np.nanmedian(fit.errors_m) < 0.030


@pytest.mark.parametrize("name", sorted(RECORDINGS))
def test_rigid_cluster_spacing_matches_real_subjects(shared_data: Path, name: str) -> None:
    """Distances between landmark markers of one segment (head, pelvis) in the neutral model
    agree with the measured ones within inter-subject variation: 25 % for breadths at equal
    height, plus 25 mm for two markers placed by palpation or on a headband (±12 mm each)."""
    markers, _, marker_set, height = _observed(shared_data, name)
    kin = build(scale(load_model(), height, 70.0), SETS[marker_set])
    neutral = marker_positions(kin, kin.neutral())
    index = {n: i for i, n in enumerate(kin.marker_names)}
    for cluster in CLUSTERS[marker_set]:
        for a, b in itertools.combinations(cluster, 2):
            measured = np.nanmedian(np.linalg.norm(markers[:, index[a]] - markers[:, index[b]],
                                                   axis=1))
            model = np.linalg.norm(neutral[index[a]] - neutral[index[b]])
            assert abs(model - measured) <= 0.25 * measured + 0.025, (a, b, model, measured)
