"""The Snakemake workflow: the sample end to end, incremental reruns, failures reported."""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml
from conftest import project_files, snakemake

from motiondb.body.model import DEFAULT_MODEL
from motiondb.db.tables import TABLES
from motiondb.files import sha256
from motiondb.formats.mmm import read_mmm
from motiondb.jobs.batches import batch_of
from motiondb.layout import Layout
from motiondb.manifest import MANIFEST_FORMAT
from motiondb.options import defaults
from motiondb.sample.writer import SUBJECTS
from motiondb.taxonomy import DEFAULT_TREE_PATH


def _table(results: Path, name: str):
    table = pq.read_table(Layout(results).table(name))
    assert table.schema.equals(TABLES[name].schema, check_metadata=False)
    return table.to_pandas()


def _planned_jobs(results: Path, *extra: str) -> list[tuple[str, str]]:
    """(rule, wildcards) of every job a dry run would execute."""
    run = snakemake("--dry-run", "--quiet", "progress", "--config", f"results={results}", *extra)
    assert run.returncode == 0, run.stderr[-2000:]
    jobs = []
    for block in re.split(r"\n(?=(?:local)?rule \w+:)", run.stdout + run.stderr):
        head = re.match(r"(?:local)?rule (\w+):", block)
        if head:
            wildcards = re.search(r"wildcards: (.*)", block)
            jobs.append((head.group(1), wildcards.group(1) if wildcards else ""))
    return jobs


def test_sample_end_to_end_tables(workflow_results: Path) -> None:
    motions = _table(workflow_results, "motions")
    raw_ids = sorted(p.name for p in (workflow_results / "sample" / "motions").iterdir())
    assert sorted(motions.motion_id) == raw_ids and len(raw_ids) >= 12
    assert set(motions.status) == {"ok"}
    assert motions.set_index("motion_id").loc["push_recovery", "has_imu"]
    assert motions.set_index("motion_id").loc["walk_medium_forceplates", "has_force"]

    markers = _table(workflow_results, "markers")
    columns = markers.groupby(["motion_id", "entity_id", "marker"], dropna=False).size()
    per_motion = columns.groupby(level="motion_id").size()
    frames = motions.set_index("motion_id").n_frames
    assert len(markers) == int((per_motion * frames[per_motion.index]).sum())
    assert (columns == frames[columns.index.get_level_values("motion_id")].to_numpy()).all()
    assert markers.z_m.max() < 2.5  # metres, not millimetres
    two = markers[markers.motion_id == "two_subjects_passing"]
    assert set(two.entity_id.dropna()) == {"s01", "s02"}
    cup = markers[(markers.motion_id == "pour_cup") & (markers.marker == "cup1")]
    assert set(cup.entity_id) == {"cup"}

    subjects = _table(workflow_results, "subjects").set_index("subject_id")
    assert subjects.loc["s02", "height_m"] == pytest.approx(1.78)
    anthropometrics = _table(workflow_results, "anthropometrics")
    assert anthropometrics.value_m.between(0.01, 1.2).all()

    files = _table(workflow_results, "files")
    for row in files.itertuples():
        base = workflow_results / "sample" if row.path.startswith("raw/") else workflow_results
        path = base / row.path.split("/", 1)[1]
        assert path.stat().st_size == row.bytes and sha256(path) == row.sha256
    derived = files[files.path.str.startswith("derived/")]
    assert derived.originated_from.str.endswith(".c3d").all()

    force = _table(workflow_results, "force_plates")
    assert set(force.plate) == {1, 2}
    imu = _table(workflow_results, "imu")
    assert set(imu.sensor) == {"IMU"} and set(imu.motion_id) == {"push_recovery"}
    tags = _table(workflow_results, "motion_tags")
    assert {"walk", "run", "pour"} <= set(tags.node_id)
    events = _table(workflow_results, "events")
    assert {"Foot Strike", "Foot Off"} <= set(events.label)


def test_private_fields_never_reach_results(workflow_results: Path) -> None:
    secrets = [v.encode() for s in SUBJECTS.values() for v in s["private"].values()]
    for path in workflow_results.rglob("*"):
        if path.is_file() and "sample" not in path.relative_to(workflow_results).parts:
            content = path.read_bytes()
            assert not any(secret in content for secret in secrets), path


def test_second_run_does_nothing(workflow_results: Path) -> None:
    assert _planned_jobs(workflow_results) == []


@pytest.mark.parametrize("field, value, batch_rules", [
    ("comment", "Edited comment.", ["describe"]),
    ("tags", ["walk", "speed/slow"], ["describe"]),
    ("date", "2026-11-03", ["analysis", "describe", "ingest", "reconstruct", "table_parts",
                            "video"]),
])
def test_editing_one_motion_reruns_only_that_motion(workflow_results: Path, tmp_path: Path,
                                                    field: str, value: object,
                                                    batch_rules: list[str]) -> None:
    """An edit of a motion's description (tags, comment) reruns its batch's description and
    the dataset-wide steps, no stage; an edit of its capture metadata reruns its batch."""
    copy = tmp_path / "results"
    shutil.copytree(workflow_results, copy, symlinks=True)
    spec_path = copy / "sample" / "motions" / "walk_fast" / "motion.yaml"
    spec = yaml.safe_load(spec_path.read_text())
    assert spec[field] != value
    spec[field] = value
    spec_path.write_text(yaml.safe_dump(spec, sort_keys=False))
    jobs = _planned_jobs(copy)
    batch = batch_of("walk_fast", defaults().batches)
    assert sorted(rule for rule, wildcards in jobs if wildcards) == batch_rules
    assert {wildcards for _, wildcards in jobs} == {"", f"batch={batch}"}
    assert sorted(rule for rule, wildcards in jobs if not wildcards) == [
        "all", "index", "privacy", "site", "tables"]


BATCH_RULES = {"describe", "ingest", "reconstruct", "analysis", "video", "table_parts"}


def test_results_of_another_output_format_are_made_again(workflow_results: Path,
                                                          tmp_path: Path) -> None:
    """Results that an older MotionDB wrote in another manifest format (its trigger files say
    so) are ingested again, with every stage after it, instead of failing as unreadable."""
    copy = tmp_path / "results"
    shutil.copytree(workflow_results, copy, symlinks=True)
    trigger = sorted((copy / "batches" / "triggers" / "ingest").glob("*.json"))[0]
    doc = json.loads(trigger.read_text())
    assert doc["formats"]["manifest"] == MANIFEST_FORMAT and doc["motions"]
    doc["formats"]["manifest"] = MANIFEST_FORMAT - 1
    trigger.write_text(json.dumps(doc))
    jobs = _planned_jobs(copy)
    assert {("ingest", f"batch={trigger.stem}"), ("reconstruct", f"batch={trigger.stem}"),
            ("analysis", f"batch={trigger.stem}")} <= set(jobs)
    assert not [job for job in jobs if job[1] and job[1] != f"batch={trigger.stem}"]
    assert json.loads(trigger.read_text())["formats"]["manifest"] == MANIFEST_FORMAT


@pytest.mark.parametrize("data_file, reruns", [
    (DEFAULT_MODEL, {"model_exports", "reconstruct", "analysis", "table_parts", "tables",
                     "privacy", "index", "site", "all"}),
    (DEFAULT_TREE_PATH, {"describe", "tables", "privacy", "index", "site", "all"}),
])
def test_editing_a_data_file_reruns_what_reads_it(workflow_results: Path, data_file: Path,
                                                  reruns: set[str]) -> None:
    """The project's data files are declared inputs: an edited model reruns the exports, every
    reconstruction and what follows, and no ingestion or video job; an edited taxonomy reruns
    the descriptions (tags are resolved there) and the dataset-wide steps, no stage. (Snakemake
    compares the inputs' checksums: the edit is a YAML comment, taken back afterwards.)"""
    with project_files(fcntl.LOCK_EX):  # no other test's workflow reads the edit
        before, content = data_file.stat(), data_file.read_bytes()
        try:
            data_file.write_bytes(content + b"\n# edited by a test\n")
            jobs = _planned_jobs(workflow_results)
        finally:
            data_file.write_bytes(content)
            os.utime(data_file, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert {rule for rule, _ in jobs} == reruns
    per_batch = [rule for rule, w in jobs if w]
    batches = len(list((workflow_results / "batches" / "ingest").glob("*.json")))
    assert len(per_batch) == batches * len(reruns & BATCH_RULES)


def test_reconstruction_tables_and_mmm_files(workflow_results: Path) -> None:
    summary = _table(workflow_results, "fit_summary")
    assert len(summary) == 15  # 14 motions, one with two subjects
    clean = summary[summary.motion_id != "walk_gaps_noise"]
    assert (clean.mean_error_m < 0.001).all() and (clean.frames_fitted == clean.frames).all()
    quality = _table(workflow_results, "fit_quality").set_index("category")
    assert {"walk", "run", "pour", "stir", "stand"} <= set(quality.index)
    assert quality.motions.sum() == len(summary)
    angles = _table(workflow_results, "joint_angles")
    knees = angles[(angles.motion_id == "run_forward") & (angles.joint == "RKx")].angle_rad
    assert -2.27 <= knees.min() < -0.8 and knees.max() <= 0.0  # a running knee flexes, in rad
    poses = _table(workflow_results, "object_poses")
    assert set(poses.object_id) == {"cup", "table", "whisk", "bowl", "stairs", "beam"}
    assert poses.error_m.max() < 0.005

    motions = read_mmm(workflow_results / "motions" / "pour_cup" / "motion.xml")
    assert [m.name for m in motions] == ["s02", "cup", "table"]
    subject = motions[0]
    root = _table(workflow_results, "root_poses")
    root = root[root.motion_id == "pour_cup"]
    assert subject.root_position_m[:, 2] == pytest.approx(root.z_m.to_numpy())
    assert subject.height_m == pytest.approx(1.78) and len(subject.joint_names) == 98


def test_batch_jobs_name_the_sample_checkpoint_as_an_input(workflow_results: Path) -> None:
    """A batch job's parameters list its motions, which reads the sample checkpoint: its inputs
    name the checkpoint's folder, else a cluster job (planning without the checkpoint's job)
    fails before its first rule (seen on SLURM, bench/slurm.sh)."""
    run = snakemake("--dry-run", "--forcerun", *sorted(BATCH_RULES), "--config",
                    f"results={workflow_results}")
    assert run.returncode == 0, run.stderr[-2000:]
    blocks = re.split(r"\n(?=(?:local)?rule \w+:)", run.stdout + run.stderr)
    jobs = [b for b in blocks if re.match(r"(?:local)?rule (\w+):", b)
            and re.match(r"(?:local)?rule (\w+):", b).group(1) in BATCH_RULES]
    assert len(jobs) == len(BATCH_RULES) * len(
        list((workflow_results / "batches" / "ingest").glob("*.json")))
    for block in jobs:
        inputs = re.search(r"input: (.*)", block).group(1).split(", ")
        assert str(workflow_results / "sample") in inputs, block[:300]
