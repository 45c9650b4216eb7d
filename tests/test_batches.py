"""Batch jobs (motiondb.jobs.batches): stable batches, each motion's stage redone exactly when
what it reads changed, records that list what was written."""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import pytest

from motiondb.files import sha256
from motiondb.jobs.batches import (
    batch_of,
    batches,
    fingerprint,
    read_record,
    read_run,
    run_batch,
    write_record,
)
from motiondb.jobs.reconstruct import ReconstructJob
from motiondb.layout import Layout
from motiondb.manifest import FileEntry, Manifest, write_manifest
from motiondb.options import defaults

LOG = logging.getLogger("test")


def test_batches_are_stable_and_independent_of_the_other_motions() -> None:
    ids = [f"walk_{i:05d}" for i in range(1000)]
    grouped = batches(ids, 32)
    assert sorted(m for members in grouped.values() for m in members) == ids
    assert all(len(b) == 3 and b.startswith("b") for b in grouped)
    sizes = [len(members) for members in grouped.values()]
    assert len(grouped) == 32 and min(sizes) > 15 and max(sizes) < 50  # a hash spreads them
    more = batches([*ids, "zz_new"], 32)
    changed = [b for b in more if more[b] != grouped.get(b)]
    assert changed == [batch_of("zz_new", 32)]  # adding a motion changes its batch only
    assert batch_of("walk_00001", 1) == "b0" and batch_of("walk_00001", 1000)[1:].isdigit()
    with pytest.raises(ValueError):
        batch_of("walk", 0)


def _writer(layout: Layout, calls: list[str], status: str = "ok"):
    def run(motion_id: str) -> str:
        calls.append(motion_id)
        path = layout.motion_table(motion_id, "com")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"com of {motion_id} #{len(calls)}")
        layout.status(motion_id, "analysis").write_text(status)
        return status

    return run


def test_a_motion_is_redone_exactly_when_its_fingerprint_changed(tmp_path: Path) -> None:
    layout = Layout(tmp_path)
    keys = {"a": "1", "b": "1", "c": "1"}
    calls: list[str] = []
    first = run_batch(layout, "analysis", ["a", "b", "c"], keys.get, _writer(layout, calls), LOG)
    assert first.computed == calls == ["a", "b", "c"]
    run = read_run(layout.motion_key("b", "analysis"))
    assert run is not None and run.fingerprint == "1" and run.status == "ok"
    assert run.outputs == {"analysis.json": sha256(layout.status("b", "analysis")),
                           "com.parquet": sha256(layout.motion_table("b", "com"))}

    calls.clear()
    keys["b"] = "2"  # what b reads changed
    layout.motion_table("c", "com").unlink()  # an output of c is gone
    again = run_batch(layout, "analysis", ["a", "b", "c"], keys.get, _writer(layout, calls), LOG)
    assert again.computed == calls == ["b", "c"]
    assert [r.motion_id for r in again.runs] == ["a", "b", "c"]
    assert again.runs[0] == first.runs[0]  # reused as it was

    calls.clear()
    layout.motion_key("a", "analysis").write_text("{broken")  # a key that cannot be read
    assert run_batch(layout, "analysis", ["a", "b", "c"], keys.get, _writer(layout, calls),
                     LOG).computed == ["a"]


def test_a_run_killed_before_its_key_is_redone(tmp_path: Path) -> None:
    layout = Layout(tmp_path)
    keys = {"a": "1"}
    run_batch(layout, "analysis", ["a"], keys.get, _writer(layout, []), LOG)
    keys["a"] = "2"

    def killed(motion_id: str) -> str:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_batch(layout, "analysis", ["a"], keys.get, killed, LOG)
    assert not layout.motion_key("a", "analysis").exists()  # the old key vouches for nothing
    calls: list[str] = []
    keys["a"] = "1"  # even back to the old inputs: the outputs may be half rewritten
    assert run_batch(layout, "analysis", ["a"], keys.get, _writer(layout, calls),
                     LOG).computed == ["a"]


def test_records_round_trip(tmp_path: Path) -> None:
    layout = Layout(tmp_path)
    outcome = run_batch(layout, "analysis", ["b", "a"], {"a": "1", "b": "1"}.get,
                        _writer(layout, [], "failed"), LOG)
    path = layout.batch_record("analysis", "b07")
    write_record(path, "analysis", "b07", outcome.runs)
    record = read_record(path)
    assert list(record) == ["a", "b"] and record["a"].status == "failed"
    assert record["a"] == next(r for r in outcome.runs if r.motion_id == "a")


def _manifest(**changes) -> Manifest:
    c3d = FileEntry("walk.c3d", "c3d", "public", "raw/motions/walk/walk.c3d", 1000, "ab" * 32)
    return replace(Manifest("walk", "ok", project="walking", files=(c3d,),
                            rate_hz=100.0, n_frames=200, duration_s=2.0), **changes)


def test_editing_where_and_when_redoes_no_reconstruction(tmp_path: Path) -> None:
    """Date, institution, project and where the raw folder is do not reach the fingerprint of
    the stages after ingestion; the capture's checksums and the options do. (Tags and comment
    are not in the manifest: motiondb.raw.description.)"""
    base = _manifest()
    same = [_manifest(institution="elsewhere", project="gait", date="2027-01-01",
                      raw_root="/elsewhere", warnings=("a warning",))]
    assert all(m.capture_digest() == base.capture_digest() for m in same)
    c3d = replace(base.files[0], sha256="cd" * 32)
    assert _manifest(files=(c3d,)).capture_digest() != base.capture_digest()
    assert _manifest(n_frames=201).capture_digest() != base.capture_digest()

    layout = Layout(tmp_path)
    ingested = run_batch(layout, "ingest", ["walk"], lambda m: "x",
                         lambda m: write_manifest(layout.manifest(m), base) or "ok", LOG)
    runs = {r.motion_id: r for r in ingested.runs}
    options = defaults().reconstruction
    job = ReconstructJob(layout, options, "model", runs, None, LOG)
    before = job.fingerprint("walk")
    write_manifest(layout.manifest("walk"), same[0])
    assert job.fingerprint("walk") == before
    write_manifest(layout.manifest("walk"), _manifest(files=(c3d,)))
    assert job.fingerprint("walk") != before
    write_manifest(layout.manifest("walk"), base)
    other = replace(options, calibrate=not options.calibrate)
    assert ReconstructJob(layout, other, "model", runs, None, LOG).fingerprint("walk") != before
    assert ReconstructJob(layout, options, "other model", runs, None,
                          LOG).fingerprint("walk") != before


def test_fingerprints_name_the_version_and_refuse_unknown_values() -> None:
    assert fingerprint("s", 1, [2]) == fingerprint("s", 1, [2]) != fingerprint("t", 1, [2])
    with pytest.raises(TypeError):
        fingerprint("s", object())
