"""Object poses: synthetic ground truth, layout checks, real object recordings, MMMTools' poses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from scipy.spatial.transform import Rotation

from motiondb.cli import main
from motiondb.errors import MotionDBError
from motiondb.formats import c3d
from motiondb.formats.mmm import read_mmm
from motiondb.recon.objects import (
    OUTLIER_M,
    estimate_layout,
    fit_object,
    layout_symmetries,
    layout_warning,
)

CUP = np.array([[0.04, 0.0, 0.02], [-0.02, 0.035, 0.09], [-0.03, -0.03, 0.05], [0.01, 0.0, 0.12]])


def _poses(n: int, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """A tumbling trajectory whose yaw runs through ±π (positions m, rotations)."""
    t = np.arange(n) / rate
    position = np.stack([0.5 * np.sin(t), 0.2 * t, 1.0 + 0.1 * np.cos(2 * t)], axis=1)
    yaw = 2.5 + 1.5 * t  # crosses π early on
    euler = np.stack([yaw, 0.4 * np.sin(1.3 * t), 0.3 * np.cos(0.7 * t)], axis=1)
    return position, Rotation.from_euler("ZYX", euler).as_matrix()


def _observe(local: np.ndarray, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    return np.einsum("nij,kj->nki", rotation, local) + position[:, None, :]


def _rotation_error_deg(rpy: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    fitted = np.array([pin.rpy.rpyToMatrix(*r) for r in rpy])
    relative = np.einsum("nji,njk->nik", fitted, rotation)
    return np.degrees(np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1, 1)))


def test_known_poses_are_recovered_with_gaps_and_an_outlier() -> None:
    rate, n = 100.0, 300
    position, rotation = _poses(n, rate)
    markers = _observe(CUP, position, rotation)
    markers += np.random.default_rng(3).normal(0.0, 0.0005, markers.shape)
    markers[40:45, :2] = np.nan  # 5 frames with two markers: a short gap
    markers[100:150, 1:] = np.nan  # 0.5 s with one marker: a long gap
    markers[200, 3] += (0.0, 0.0, 0.05)  # a ghost marker 5 cm off
    fit = fit_object("cup", CUP, markers, rate, max_gap_s=0.1)
    status = np.array(fit.status)
    assert (status[40:45] == "interpolated").all() and (status[100:150] == "gap").all()
    assert np.isnan(fit.position_m[100:150]).all()
    fitted = status == "fitted"
    assert fitted.sum() == n - 55
    position_error = np.linalg.norm(fit.position_m - position, axis=1)
    angle_error = _rotation_error_deg(fit.rpy_rad[fitted], rotation[fitted])
    # 0.5 mm noise on markers 5-10 cm apart: about half a degree
    assert position_error[fitted].max() < 0.002 and angle_error.max() < 2.0
    assert np.median(angle_error) < 0.7
    assert position_error[40:45].max() < 0.005  # interpolated across 50 ms
    assert fit.markers_used[200] == 3 and fit.max_error_m[200] > OUTLIER_M  # ghost left out
    assert position_error[200] < 0.002
    # roll-pitch-yaw stay continuous through yaw = ±π
    steps = np.abs(np.diff(fit.rpy_rad[:100], axis=0))
    assert steps.max() < 0.1


def test_symmetric_layouts_are_found() -> None:
    square = np.array([[0.1, 0, 0], [0, 0.1, 0], [-0.1, 0, 0], [0, -0.1, 0]])
    assert np.degrees(layout_symmetries(square)) == pytest.approx([90.0, 180.0], abs=1e-3)
    triangle = np.array([[0.1, 0, 0], [-0.05, 0.0866025, 0], [-0.05, -0.0866025, 0]])
    assert np.degrees(layout_symmetries(triangle)) == pytest.approx([120.0, 180.0], abs=1e-3)
    assert layout_symmetries(CUP) == []
    assert layout_warning("cup", CUP) is None
    nearly = square + np.array([[0.002, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]])
    message = layout_warning("box", nearly)
    assert message is not None and "box" in message and "90°" in message


def test_layout_estimate_recovers_the_marker_geometry() -> None:
    position, rotation = _poses(200, 100.0)
    markers = _observe(CUP, position, rotation)
    markers += np.random.default_rng(4).normal(0.0, 0.0005, markers.shape)
    layout = estimate_layout(markers)
    distances = np.linalg.norm(CUP[:, None] - CUP[None], axis=2)
    found = np.linalg.norm(layout[:, None] - layout[None], axis=2)
    np.testing.assert_allclose(found, distances, atol=2e-4)
    with pytest.raises(MotionDBError, match="no frame"):
        estimate_layout(np.full((3, 4, 3), np.nan))


def _labelled(recording: c3d.C3DRecording, names: list[str]) -> np.ndarray:
    full = [p + label for p, label in zip(recording.prefixes, recording.labels, strict=True)]
    return recording.markers[:, [full.index(n) for n in names]]


@pytest.mark.parametrize(
    ("file", "names", "gapped"),
    [
        ("Whole_body_stick_6_markers_and_puck_left_handed_ti003.c3d",
         [f"Subject 8Stick {i}" for i in range(1, 7)], False),
        ("Vicon.c3d", ["boitegauche_ext", "boitegauche_int", "boitedroite_int", "boitedroite_ext",
                       "boiteavant_gauche", "boiteavant_droit", "boitearriere_droit",
                       "boitearriere_gauche"], True),
    ],
)
def test_real_rigid_objects_fit_within_millimetres(
    shared_data: Path, file: str, names: list[str], gapped: bool
) -> None:
    recording = c3d.read_c3d(shared_data / "c3d" / "objects" / file)
    markers = _labelled(recording, names)
    layout = estimate_layout(markers)
    fit = fit_object("object", layout, markers, recording.rate_hz, max_gap_s=0.1)
    status = np.array(fit.status)
    assert (status != "gap").all()
    assert ("interpolated" in status) == (np.isfinite(markers).all(axis=2).sum(axis=1) < 3).any()
    assert np.nanmedian(fit.error_m) < 0.002  # a rigid object: millimetre residuals
    assert np.nanpercentile(fit.max_error_m, 95) < 0.01
    if gapped:
        assert (fit.markers_used < len(names)).any()


def test_two_marker_puck_has_no_pose(shared_data: Path) -> None:
    file = shared_data / "c3d" / "objects" / "Left_handed_shooter_stick_and_puck_top_right001.c3d"
    recording = c3d.read_c3d(file)
    puck = _labelled(recording, ["Puck1", "Puck2"])
    fit = fit_object("puck", np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]]), puck,
                     recording.rate_hz, max_gap_s=0.1)
    assert set(fit.status) == {"gap"} and np.isnan(fit.position_m).all()


@pytest.mark.parametrize("name", ["true_cup_small", "true_milk_small"])
def test_kit_objects_match_mmmtools_poses(shared_data: Path, name: str) -> None:
    """MMMTools' object poses in the KIT bimanual files: the marker layout is taken from
    MMMTools' own poses on the even frames; our fit on the odd frames is compared with them."""
    path = shared_data / "mmm" / "kit-bimanual" / "Pour_files_motions_2967_Pour1_cs_ms_0_20l_04.xml"
    motion = next(m for m in read_mmm(path) if m.name == name)
    rotation = np.array([pin.rpy.rpyToMatrix(*r) for r in motion.root_rpy_rad])
    local = np.einsum("nji,nkj->nki", rotation, motion.markers_m - motion.root_position_m[:, None])
    layout = np.nanmean(local[0::2], axis=0)
    odd = slice(1, None, 2)
    fit = fit_object(name, layout, motion.markers_m[odd], 10.0, max_gap_s=0.0)
    fitted = np.array(fit.status) == "fitted"
    assert fitted.mean() > 0.9
    position_mm = 1e3 * np.linalg.norm(
        fit.position_m[fitted] - motion.root_position_m[odd][fitted], axis=1
    )
    angle_deg = _rotation_error_deg(fit.rpy_rad[fitted], rotation[odd][fitted])
    assert np.median(position_mm) < 0.5 and np.median(angle_deg) < 0.3
    assert np.percentile(position_mm, 95) < 2.0 and np.percentile(angle_deg, 95) < 1.0


def test_object_command_writes_a_model_from_a_recording(shared_data: Path, capsys) -> None:
    file = shared_data / "c3d" / "objects" / "Vicon.c3d"
    names = ["gauche_ext", "gauche_int", "droite_int", "droite_ext", "avant_gauche"]
    assert main(["object", str(file), "--prefix", "boite", "--markers", ",".join(names),
                 "--label", "box"]) == 0
    model = yaml.safe_load(capsys.readouterr().out)
    assert model["label"] == "box" and list(model["markers"]) == names
    layout = np.array(list(model["markers"].values()))
    recording = c3d.read_c3d(file)
    observed = _labelled(recording, ["boite" + n for n in names])
    fit = fit_object("box", layout, observed, recording.rate_hz, max_gap_s=0.1)
    assert np.nanmedian(fit.error_m) < 0.001
    assert main(["object", str(file), "--markers", "nope,gauche_ext,x"]) == 2
    assert "no markers nope" in capsys.readouterr().err
