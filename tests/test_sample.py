"""The bundled synthetic sample dataset: coverage, determinism and agreement with ground truth."""

from __future__ import annotations

import filecmp
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from motiondb.body.kinematics import segment_poses
from motiondb.body.model import load_marker_sets
from motiondb.formats import c3d
from motiondb.media import video
from motiondb.raw.loader import load_dataset
from motiondb.sample import synthetic
from motiondb.sample.writer import OBJECTS, SUBJECTS, subject_kinematics, write_sample
from motiondb.taxonomy import load_tree


@pytest.fixture(scope="module")
def raw(sample_dataset: Path) -> Path:
    return sample_dataset


def _truth(raw: Path, motion: str) -> dict:
    table = pq.read_table(raw / "ground_truth" / motion / "joint_angles.parquet").to_pandas()
    return {s: group for s, group in table.groupby("subject")}


def test_sample_covers_the_required_variety(raw: Path) -> None:
    dataset = load_dataset(raw, resolve_tag=load_tree().resolve,
                           marker_sets=tuple(load_marker_sets()))
    assert not dataset.problems
    assert len(dataset.motions) >= 12
    heights = {s.height_m for s in dataset.subjects}
    masses = {s.mass_kg for s in dataset.subjects}
    assert len(heights) >= 3 and len(masses) >= 3
    tree = load_tree()
    paths = {tree.path(t) for m in dataset.motions for t in m.tags}
    for needed in ("motion/locomotion/bipedal/walk", "motion/locomotion/bipedal/run",
                   "modalities/speed/slow", "modalities/speed/fast", "modalities/direction/turn",
                   "modalities/direction/backward", "motion/locomotion/go upstairs",
                   "motion/locomotion/bipedal/balance", "motion/manipulation/pour",
                   "modalities/perturbation/result/recovery"):
        assert needed in paths
    assert any(len(m.subjects) == 2 for m in dataset.motions)
    kinds = {o.kind for o in dataset.objects}
    assert kinds == {"manipulated", "environment"}
    assert all(any(f.kind == "video" for f in m.files) for m in dataset.motions)


def test_c3d_markers_are_the_models_virtual_markers_plus_noise(raw: Path) -> None:
    for motion, noise in (("walk_slow", 0.0005), ("two_subjects_passing", 0.0005),
                          ("walk_gaps_noise", 0.0015)):
        recording = c3d.read_c3d(raw / "motions" / motion / f"{motion}.c3d")
        for subject, truth in _truth(raw, motion).items():
            kin = subject_kinematics(subject)
            q = truth[list(kin.coordinate_names)].to_numpy()
            expected = synthetic.markers_of(kin, q)
            prefix = subject if motion == "two_subjects_passing" else ""
            columns = [i for i, p in enumerate(recording.prefixes) if p == prefix]
            labels = [recording.labels[i] for i in columns]
            assert labels == list(kin.marker_names)
            error = recording.markers[:, columns] - expected
            finite = np.isfinite(error)
            assert finite.mean() > 0.9
            assert np.std(error[finite]) == pytest.approx(noise, rel=0.1)
            assert np.abs(error[finite]).max() < 6 * noise


def test_ground_truth_respects_limits_and_holds_stance_feet(raw: Path) -> None:
    for motion in ("walk_medium_forceplates", "run_forward", "walk_turn_left", "beam_walk"):
        for subject, truth in _truth(raw, motion).items():
            kin = subject_kinematics(subject)
            q = truth[list(kin.coordinate_names)].to_numpy()
            assert np.all(q[:, 6:] >= kin.lower[6:] - 1e-12)
            assert np.all(q[:, 6:] <= kin.upper[6:] + 1e-12)
            data = kin.new_data()
            for side in ("l", "r"):
                contact = truth[f"{side}_foot_contact"].to_numpy()
                feet = np.array([segment_poses(kin, row, data)[f"{side}_hindfoot"].translation
                                 for row in q])
                still = contact[1:] & contact[:-1]
                speed = np.linalg.norm(np.diff(feet, axis=0), axis=1)[still] * 100.0
                assert 0.2 < contact.mean() < 0.9
                assert speed.max() < 0.12  # m/s: a planted foot does not slide


def test_object_markers_follow_true_object_poses(raw: Path) -> None:
    poses = pq.read_table(raw / "ground_truth" / "pour_cup" / "object_poses.parquet").to_pandas()
    recording = c3d.read_c3d(raw / "motions" / "pour_cup" / "pour_cup.c3d")
    cup = poses[poses.object == "cup"]
    rotation = cup[[f"r{i}{j}" for i in range(3) for j in range(3)]].to_numpy().reshape(-1, 3, 3)
    translation = cup[["x_m", "y_m", "z_m"]].to_numpy()
    moved = np.linalg.norm(translation[-1] - translation[0]) + np.ptp(translation[:, 2])
    assert moved > 0.05  # the cup is lifted and put down elsewhere
    for name, local in OBJECTS["cup"].markers.items():
        column = recording.labels.index(name)
        expected = np.einsum("nij,j->ni", rotation, np.array(local)) + translation
        assert np.abs(recording.markers[:, column] - expected).max() < 0.004


def test_force_plates_and_imu_channels(raw: Path) -> None:
    recording = c3d.read_c3d(raw / "motions" / "walk_medium_forceplates"
                             / "walk_medium_forceplates.c3d")
    assert len(recording.force_plates) == 2
    weight = SUBJECTS["s02"]["mass"] * 9.80665
    for plate in recording.force_plates:
        loaded = plate.forces[:, 2] > 50.0
        assert 0.2 < loaded.sum() / recording.analog.rate_hz < 1.0  # one stance, s
        assert 0.9 * weight < plate.forces[loaded, 2].max() < 1.6 * weight
        low, high = plate.corners[:, :2].min(0), plate.corners[:, :2].max(0)
        cop = plate.cop[loaded, :2]
        assert np.all((cop >= low - 1e-9) & (cop <= high + 1e-9))
    push = c3d.read_c3d(raw / "motions" / "push_recovery" / "push_recovery.c3d")
    labels = list(push.analog.labels)
    assert push.analog.units[labels.index("Push.Fy")] == "N"
    assert push.analog.data[:, labels.index("Push.Fy")].max() == pytest.approx(120.0, rel=0.01)
    acc = push.analog.data[:, [labels.index(f"IMU.Acc{a}") for a in "XYZ"]]
    quiet = push.analog_times < 0.5
    assert np.linalg.norm(acc[quiet], axis=1) == pytest.approx(9.80665, abs=0.05)


def test_videos_are_real_and_cover_their_capture(raw: Path) -> None:
    for motion in ("walk_slow", "pour_cup"):
        spec = yaml.safe_load((raw / "motions" / motion / "motion.yaml").read_text())
        entry = next(f for f in spec["files"] if f["kind"] == "video")
        info = video.probe(raw / "motions" / motion / entry["path"])
        recording = c3d.read_c3d(raw / "motions" / motion / f"{motion}.c3d")
        assert info.codec == "h264" and info.fps == 25.0
        assert video.check_sync(info, entry["sync_offset_s"], recording.duration_s) == []


def test_generation_is_byte_identical(workflow_results: Path, tmp_path: Path) -> None:
    """The sample the workflow generated in its own process equals one generated here."""
    raw = workflow_results / "sample"
    write_sample(tmp_path, only={9, 10})  # push_recovery, pour_cup
    ids = ["push_recovery", "pour_cup"]
    for motion in ids:
        comparison = filecmp.dircmp(raw / "motions" / motion, tmp_path / "motions" / motion)
        assert comparison.left_list == comparison.right_list
        _, mismatch, errors = filecmp.cmpfiles(raw / "motions" / motion,
                                               tmp_path / "motions" / motion,
                                               comparison.left_list, shallow=False)
        assert not mismatch and not errors
    for name in ("dataset.yaml", "subjects/s01.yaml", "objects/cup.obj"):
        assert (raw / name).read_bytes() == (tmp_path / name).read_bytes()


def test_sample_command_writes_a_valid_scale_dataset(tmp_path: Path) -> None:
    from motiondb.cli import main

    assert main(["sample", "--out", str(tmp_path), "--walks", "2", "--seconds", "1"]) == 0
    dataset = load_dataset(tmp_path, resolve_tag=load_tree().resolve,
                           marker_sets=tuple(load_marker_sets()))
    assert [m.id for m in dataset.motions] == ["walk_00000", "walk_00001"]
    assert not dataset.problems
    truth = pq.read_table(tmp_path / "ground_truth" / "walk_00001" / "joint_angles.parquet")
    assert truth.num_rows == 100
