"""Planning the workflow on a hostile raw dataset (a dry run): it never aborts on one motion,
plans only the motions, and reports the dataset's problems on stderr."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from conftest import snakemake

from motiondb.jobs.batches import batches
from motiondb.options import defaults
from motiondb.resources import PROJECT_ROOT
from motiondb.sample.writer import write_scale_sample


@pytest.fixture(scope="module")
def hostile(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Four walks, three with broken metadata, and folders below motions/ that are not motions."""
    raw = tmp_path_factory.mktemp("hostile") / "raw"
    write_scale_sample(raw, 4, seconds=0.5)
    motions = raw / "motions"
    spec = motions / "walk_00001/motion.yaml"
    spec.write_bytes(spec.read_bytes().replace(b"Walk at", b"Walk \xe0 la"))  # Latin-1
    (motions / "walk_00002/motion.yaml").write_text("comment: " + "[" * 50_000 + "\n")
    doc = yaml.safe_load((motions / "walk_00003/motion.yaml").read_text())
    doc["subjects"][0]["id"] = "s01\0"
    doc["files"].append({"path": "\0", "kind": "video", "visibility": "public",
                         "sync_offset_s": 0})
    (motions / "walk_00003/motion.yaml").write_text(yaml.safe_dump(doc))
    for name in ("UPPER", "café", "x..y", "walk\u202e", "walk\n", ".hidden-motion"):
        (motions / name).mkdir()
        (motions / name / "motion.yaml").write_text("broken: [\n")
    (motions / "linked").symlink_to(tmp_path_factory.mktemp("outside"))
    return raw


def test_a_dry_run_plans_the_motions_and_reports_the_problems(
    hostile: Path, tmp_path: Path
) -> None:
    run = snakemake("--dry-run", "--config", f"raw={hostile}", f"results={tmp_path}",
                    cwd=PROJECT_ROOT)

    assert run.returncode == 0, run.stderr[-3000:]
    planned = re.findall(r"rule ingest:\n(?:.*\n)*?\s+wildcards: batch=(\S+)", run.stdout)
    motions = ["walk_00000", "walk_00001", "walk_00002", "walk_00003"]  # no other folder
    assert sorted(planned) == sorted(batches(motions, defaults().batches))
    assert "Traceback" not in run.stderr and "Exception" not in run.stderr
    # the names, and the motion files that cannot be read; walk_00003's schema problems are
    # its failure when ingested (planning reads each motion.yaml once and checks no schema)
    head = f"MotionDB: the raw dataset {hostile} has 8 problem(s); the motions concerned fail"
    assert head in run.stderr
    for shown in ("UPPER", "café", "x..y", "walk\\u202e", "walk\\n/motion.yaml", "linked"):
        assert f"{hostile}/motions/{shown}" in run.stderr
    assert "walk_00001/motion.yaml: expected UTF-8 text, found the byte 0xe0" in run.stderr
    assert "walk_00002/motion.yaml" in run.stderr and "walk_00003" not in run.stderr
    assert "... and" not in run.stderr  # at most 10 are shown
    assert ".hidden-motion" not in run.stderr + run.stdout
