"""A lab's hostile data: failures stay the motion's, private values and withheld data never
reach an output, and the run says what failed (issue 14)."""

from __future__ import annotations

import csv
import json
import logging
import os
import shutil
import signal
import subprocess
import tarfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from conftest import project_files, snakemake
from lab import (
    BATCHES,
    FAILED,
    checkout,
    held,
    hostile_lab,
    published,
    wait_for,
    workflow_command,
)

from motiondb.db import index
from motiondb.jobs.batches import batch_of
from motiondb.layout import TABLES, Layout
from motiondb.privacy import PrivacyError, check_tables, load_gate, require_clean
from motiondb.release.archive import build_release
from motiondb.resources import PROJECT_ROOT
from motiondb.sample.writer import SUBJECTS
from motiondb.stage import StageTimeout, guarded, public_message, time_limit
from motiondb.taxonomy import load_tree
from motiondb.web.site import build_site
from motiondb.workflow import coerce_config


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, object]:
    """The hostile dataset run through the workflow, calibration switched on from the command
    line (issue 14, item 5); (raw, results, finished process)."""
    raw = tmp_path_factory.mktemp("raw")
    hostile_lab(raw)
    results = tmp_path_factory.mktemp("results")
    with project_files():
        run = subprocess.run(workflow_command(raw, results), cwd=PROJECT_ROOT,
                             capture_output=True, text=True)
    return raw, results, run


def _table(results: Path, name: str):
    return pq.read_table(Layout(results).table(name)).to_pandas()


def test_every_failure_is_the_motions_and_the_run_finishes(lab) -> None:
    _, results, run = lab
    assert run.returncode == 1, run.stderr[-3000:]  # motions failed; every output is complete
    for output in ("index/motiondb.duckdb", "site/index.html", "reports/privacy.json"):
        assert (results / output).is_file(), output
    motions = _table(results, "motions").set_index("motion_id")
    assert motions.status.to_dict() == {f"walk_{i:05d}": "failed" if f"walk_{i:05d}" in FAILED
                                        else "ok" for i in range(5)}
    assert motions.failed_stage.dropna().to_dict() == FAILED
    stages = _table(results, "motion_stages")
    assert len(stages) == 5 * 5  # ingest, describe, reconstruct, analysis, video
    skipped = stages[(stages.motion_id == "walk_00002") & (stages.stage == "analysis")]
    assert skipped.status.item() == "skipped" and "reconstruction failed" in skipped.error.item()
    report = json.loads((results / "reports" / "run.json").read_text())
    assert (report["motions"], report["ok"]) == (5, 2)
    with open(results / "reports" / "failures.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert {r["motion_id"]: r["stage"] for r in rows} == FAILED
    summary = run.stderr[run.stderr.index("MotionDB: 5 motions"):]
    assert summary.startswith("MotionDB: 5 motions, 2 ok, 3 failed")
    for motion, stage in FAILED.items():
        assert f"{motion} [{stage}]: " in summary
    # job blocks are shown: a job that fails names its batch, whose log names the motions
    batch = batch_of("walk_00002", BATCHES)
    assert f"wildcards: batch={batch}" in run.stdout + run.stderr


def test_errors_name_the_file_and_no_local_path(lab) -> None:
    raw, results, _ = lab
    errors = _table(results, "motions").set_index("motion_id").error.dropna().to_dict()
    assert errors["walk_00001"].startswith("raw/motions/walk_00001/walk_00001.c3d: truncated")
    assert errors["walk_00002"].startswith("subject s03: no frame fitted (0 of 50; at most 0 of "
                                           "its 53 markers seen in a frame")
    for text in _table(results, "motion_stages").error.dropna():
        assert str(raw) not in text and str(results) not in text and "/tmp" not in text


def test_calibration_from_the_command_line(lab) -> None:
    _, results, _ = lab
    calibration = _table(results, "subject_calibration")
    # walk_00004: internal; walk_00003's description failed (its comment is withheld), not
    # its capture
    assert set(calibration.motion_id) == {"walk_00000", "walk_00003"}
    scales = calibration[calibration.quantity == "segment_scale"].value
    assert len(scales) and (scales != 1.0).any()


def test_no_private_value_in_any_output(lab) -> None:
    _, results, _ = lab
    secrets = [v.casefold() for s in SUBJECTS.values() for v in s["private"].values()]
    for path in results.rglob("*"):
        if path.is_file():
            text = path.read_bytes().decode("latin-1").casefold()
            assert not any(secret in text for secret in secrets), path
    leak = _table(results, "motion_stages").set_index(["motion_id", "stage"]).error
    assert "comment: contains subject s01's private.name" in leak[("walk_00003", "describe")]
    assert _table(results, "motions").set_index("motion_id").comment.isna()["walk_00003"]


def test_internal_capture_data_stay_internal(lab) -> None:
    _, results, _ = lab
    for name in ("markers", "analog", "root_poses", "joint_angles", "fit_frames", "com"):
        assert "walk_00004" not in set(_table(results, name).motion_id), name
    files = _table(results, "files")
    assert not files.path.str.contains("walk_00004").any()
    assert (files.visibility == "public").all()
    assert not (results / "site" / "data" / "motion" / "walk_00004.js").exists()
    page = (results / "site" / "motion" / "walk_00004.html").read_text()
    assert "capture data of this motion are internal" in page
    assert not list((results / "site").rglob("*walk_00004.c3d"))


def test_failed_stages_are_shown_on_the_site(lab) -> None:
    _, results, _ = lab
    page = (results / "site" / "motion" / "walk_00002.html").read_text()
    assert "Stage reconstruct failed: subject s03: no frame fitted" in page
    assert '<tr class="skipped"><td>analysis</td><td>skipped</td>' in page


def test_release_ships_the_models_its_motions_name(lab, tmp_path: Path) -> None:
    raw, results, _ = lab
    out = tmp_path / "release"
    index = build_release(results, raw, out, part_max_mb=2000, date="2024-05-01")
    shipped = {m for a in index["archives"] for m in a["motions"]}
    assert shipped == {"walk_00000"}  # failed motions and internal capture data stay out
    tree = tmp_path / "unpacked"
    for archive in sorted(out.glob("*.tar.gz")):
        with tarfile.open(archive) as tar:
            tar.extractall(tree, filter="data")
    (root,) = tree.iterdir()
    xml = root / "motions" / "walk_00000" / "motion.xml"
    for model in ET.parse(xml).getroot().iter("Model"):
        assert (xml.parent / model.get("path")).is_file(), model.get("path")
    assert "nan" not in xml.read_text().lower()


def test_a_blank_capture_writes_no_nan_into_its_mmm_file(lab) -> None:
    _, results, _ = lab
    text = (results / "motions" / "walk_00002" / "motion.xml").read_text()
    assert "nan" not in text.lower()


def test_gate_stops_the_site_and_the_release(lab, tmp_path: Path) -> None:
    """A private value that reaches the tables (here: a comment edited after the gate ran)
    stops the privacy rule, the index, the site and the release, naming table, column, row
    and subject."""
    raw, results, _ = lab
    copy = tmp_path / "results"
    shutil.copytree(results, copy, ignore=shutil.ignore_patterns("sample"))
    motions = pq.read_table(copy / "tables" / "motions.parquet")
    comments = motions["comment"].to_pylist()
    comments[0] = "Bob Example was here"
    table = motions.set_column(motions.schema.get_field_index("comment"), "comment",
                               [comments])
    pq.write_table(table, copy / "tables" / "motions.parquet")
    gate = load_gate(raw / "subjects", copy / "reports" / "privacy.json")
    tables = {name: Layout(copy).table(name) for name in TABLES}
    (finding,) = check_tables(gate, {n: Layout(copy).table_files(n) for n in TABLES})
    assert str(finding) == ("tables/motions.parquet: column comment, row 0 "
                            "(motion_id=walk_00000): contains subject s02's private.name; "
                            "not publishable")
    target = copy / "index" / "motiondb.duckdb"
    before = index.contents(target)
    with pytest.raises(PrivacyError, match=r"index/motiondb\.duckdb: motions: column comment"):
        index.build_index(tables, load_tree(), target, check=lambda built: require_clean(
            gate.check_duckdb("index/motiondb.duckdb", built)))
    assert index.contents(target) == before  # the old index stays in place
    page = copy / "site" / "motion" / "walk_00000.html"
    before_page = page.read_bytes()
    with pytest.raises(PrivacyError, match=r"site/motion/walk_00000\.html: contains subject s02"):
        build_site(copy, copy / "site", index=target, gate=gate, player=False,
                   tag_queries=False)
    assert page.read_bytes() == before_page  # the page that would show it is not written
    with pytest.raises(PrivacyError) as caught:
        build_release(copy, raw, tmp_path / "release", part_max_mb=2000, date="2024-05-01")
    message = str(caught.value)
    assert "tables/motions.parquet: column comment, row 0 (motion_id=walk_00000)" in message
    assert "subject s02's private.name" in message and "Bob" not in message
    assert not (tmp_path / "release" / "release.json").exists()


def test_a_read_only_results_folder_is_refused_before_any_job(lab, tmp_path: Path) -> None:
    raw, _, _ = lab
    results = tmp_path / "results"
    results.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m,ro", "tmpfs", str(results)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a read-only tmpfs here")
    try:
        run = snakemake("--config", f"raw={raw}", f"results={results}")
    finally:
        subprocess.run(["umount", "-l", str(results)], check=False)
    assert run.returncode != 0
    assert (f"{results}: cannot write the results folder (Read-only file system); give the run "
            "a writable folder") in run.stderr
    assert "localrule ingest_motion" not in run.stdout + run.stderr  # no job started


def test_config_values_from_the_command_line_get_their_types(tmp_path: Path) -> None:
    config = {"ik": {"calibrate": "true", "object_max_gap_s": "0.2", "solver": "lm",
                     "marker_weights": {"LASI": "2"}},
              "video": {"detect_short_sides_px": ["384", "512"], "detect_every": "3"},
              "raw": "", "results": "out"}
    coerce_config(config, Path(__file__).parents[1] / "config" / "schemas" / "config.yaml")
    assert config["ik"] == {"calibrate": True, "object_max_gap_s": 0.2, "solver": "lm",
                            "marker_weights": {"LASI": 2.0}}
    assert config["video"] == {"detect_short_sides_px": [384, 512], "detect_every": 3}
    config = {"ik": {"calibrate": "maybe"}}
    coerce_config(config, Path(__file__).parents[1] / "config" / "schemas" / "config.yaml")
    assert config["ik"]["calibrate"] == "maybe"  # left for the schema to refuse


def test_a_stage_that_fails_in_any_way_is_recorded() -> None:
    log = logging.getLogger("test")
    _, status = guarded("m1", "analysis", lambda: 1 / 0, log)
    assert (status.status, status.error) == ("failed", "internal error ZeroDivisionError: "
                                                       "division by zero (see the log)")

    def spin():
        while True:
            pass

    _, status = guarded("m1", "video", spin, log, timeout_s=0.2)
    assert status.status == "failed" and "time limit of 0.2 s" in status.error
    result, status = guarded("m1", "ingest", lambda: 7, log)
    assert (result, status.status, status.error) == (7, "ok", None)
    with pytest.raises(StageTimeout), time_limit(0.1):
        spin()
    assert public_message("/data/raw/motions/m1/a.c3d: bad", [("/data/raw", "raw")]) == (
        "raw/motions/m1/a.c3d: bad")


@pytest.fixture(scope="module")
def lab_again(tmp_path_factory: pytest.TempPathFactory):
    """The same hostile dataset, generated and run again from another checkout, in other
    folders, another time zone and locale, through the faults of issue 14: the results disk
    full (when a tmpfs can be mounted), the run killed with SIGKILL and resumed, and a second
    checkout starting on the same results folder while the resumed run writes it.
    Yields (raw, results, {fault: finished process})."""
    base = tmp_path_factory.mktemp("again")
    raw = base / "raw"
    hostile_lab(raw)
    results = base / "results"
    results.mkdir()
    first, other = checkout(base / "checkout"), checkout(base / "other-checkout")
    env = {**os.environ, "TZ": "Pacific/Kiritimati", "LC_ALL": "POSIX", "LANG": "POSIX"}
    command = workflow_command(raw, results, lock=True)  # its own checkouts: stale locks
    faults = {}
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(results)],
                             capture_output=True).returncode == 0
    try:
        with project_files():  # the checkout's files, not edited meanwhile
            if mounted:
                faults["disk full"] = subprocess.run(command, cwd=first, env=env, text=True,
                                                     capture_output=True)
                subprocess.run(["mount", "-o", "remount,size=512m", str(results)], check=True)
            killed = subprocess.Popen(command, cwd=first, env=env, start_new_session=True,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            wait_for(lambda: held(results / ".motiondb.lock") or killed.poll() is not None)
            time.sleep(2.0)  # jobs are running
            os.killpg(killed.pid, signal.SIGKILL)
            killed.wait()
            faults["stale locks"] = sorted((first / ".snakemake" / "locks").glob("*.lock"))
            resumed = subprocess.Popen(command, cwd=first, env=env, text=True,
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            wait_for(lambda: held(results / ".motiondb.lock") or resumed.poll() is not None)
            faults["second checkout"] = subprocess.run(command, cwd=other, env=env, text=True,
                                                       capture_output=True)
            out, err = resumed.communicate()
            faults["resumed"] = subprocess.CompletedProcess(command, resumed.returncode, out, err)
        yield raw, results, faults
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(results)], check=False)


def test_faults_leave_no_partial_output(lab_again) -> None:
    _, results, faults = lab_again
    if "disk full" in faults:
        full = faults["disk full"]
        assert full.returncode != 0
        assert "the disk of the results folder" in full.stderr and "is full" in full.stderr
    assert faults["stale locks"], "the killed run left no Snakemake lock to recover from"
    resumed = faults["resumed"]
    assert resumed.returncode == 1, resumed.stderr[-3000:]  # 3 motions failed, as in one run
    assert "removed 2 Snakemake lock file(s) of a run that was killed" in resumed.stderr
    second = faults["second checkout"]
    assert second.returncode != 0
    assert "another MotionDB run is writing this results folder (pid " in second.stderr
    for path in results.rglob("*"):
        if path.suffix == ".parquet":
            pq.read_table(path)  # complete files only: no truncated output is in place
        elif path.suffix == ".json":
            json.loads(path.read_text())


def test_builds_elsewhere_are_byte_identical(lab, lab_again, tmp_path: Path) -> None:
    """Other folders, time zone and locale, interrupted by faults: the same bytes."""
    (raw, results, _), (raw_again, results_again, _) = lab, lab_again
    first, second = published(results), published(results_again)
    assert sorted(first) == sorted(second)
    differ = [name for name in first if first[name] != second[name]]
    assert differ == []
    indexes = [r / "index" / "motiondb.duckdb" for r in (results, results_again)]
    assert index.contents(indexes[0]) == index.contents(indexes[1])  # their bytes differ
    sums = []
    for source, data in ((raw, results), (raw_again, results_again)):
        out = tmp_path / data.name
        build_release(data, source, out, part_max_mb=2000, date="2024-05-01")
        sums.append((out / "SHA256SUMS").read_text())
    assert sums[0] == sums[1]
