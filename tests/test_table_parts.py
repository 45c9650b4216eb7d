"""A batch's parts of the partitioned tables: the motions' rows in order, in row groups of
GROUP_ROWS rows (readers pay per group: one per motion made a 10,000-motion site read its fit
summaries in 3.7 s)."""

from __future__ import annotations

import shutil
from dataclasses import replace
from itertools import pairwise
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from motiondb.db import parts, tables
from motiondb.files import sha256
from motiondb.jobs import tables as part_jobs
from motiondb.jobs.batches import read_records
from motiondb.layout import PARTITIONED, STAGES, Layout


def _com_rows(motion: str, frames: int) -> pa.Table:
    """A motion's rows of the com table (numbers by frame)."""
    values: dict[str, object] = {}
    for field in tables.TABLES["com"].schema:
        if field.name in ("motion_id", "subject_id"):
            values[field.name] = [motion if field.name == "motion_id" else "s01"] * frames
        elif pa.types.is_integer(field.type):
            values[field.name] = list(range(frames))
        elif pa.types.is_floating(field.type):
            values[field.name] = np.arange(frames, dtype=float) / 100
        else:
            values[field.name] = [None] * frames
    return tables.to_arrow("com", values)


@pytest.mark.parametrize("group", [7, 1000])
def test_parts_hold_the_rows_in_groups_of_bounded_size(tmp_path: Path, group: int,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(parts, "GROUP_ROWS", group)
    motions = [_com_rows(f"m{k:02d}", frames) for k, frames in enumerate((3, 5, 0, 11, 2))]
    part = parts.PartWriter("com", tmp_path / "com" / "b0.parquet")
    for rows in motions:
        part.add(rows)
    part.close()
    written = pq.ParquetFile(tmp_path / "com" / "b0.parquet")
    sizes = [written.metadata.row_group(g).num_rows for g in range(written.num_row_groups)]
    total = sum(m.num_rows for m in motions)
    assert sizes == [group] * (total // group) + ([total % group] if total % group else [])
    assert written.read().equals(pa.concat_tables(motions))
    assert not list((tmp_path / "com").glob(".*"))  # no temporary file left


def test_a_part_s_bytes_do_not_depend_on_how_its_rows_were_added(tmp_path: Path) -> None:
    """Rows added at once or a motion at a time (as known rows and rows made again mix) give
    the same file: enough distinct hashes that the dictionary overflows mid-chunk."""
    rng = np.random.default_rng(7)
    count = 40_000
    files = tables.to_arrow("files", {
        "motion_id": [f"m{k // 20:05d}" for k in range(count)],
        "path": [f"derived/motions/m{k // 20:05d}/f{k % 20}.parquet" for k in range(count)],
        "kind": ["table"] * count, "bytes": list(range(count)),
        "sha256": [rng.bytes(32).hex() for _ in range(count)],
        "visibility": ["public"] * count, "originated_from": [None] * count})
    made = {}
    for label, step in (("once", count), ("motions", 20), ("odd", 7)):
        part = parts.PartWriter("files", tmp_path / label / "files.parquet")
        for start in range(0, count, step):
            part.add(files.slice(start, step))
        part.close()
        made[label] = (tmp_path / label / "files.parquet").read_bytes()
    assert made["once"] == made["motions"] == made["odd"]


def test_a_part_reader_gives_each_asked_motion_its_rows(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """Motions asked in id order get exactly their rows, also across row groups; motions not
    asked are passed over and an absent one gets none."""
    monkeypatch.setattr(parts, "GROUP_ROWS", 7)
    motions = {f"m{k:02d}": _com_rows(f"m{k:02d}", frames)
               for k, frames in enumerate((3, 5, 0, 11, 2, 9, 1))}
    part = parts.PartWriter("com", tmp_path / "com.parquet")
    for rows in motions.values():
        part.add(rows)
    part.close()
    assert pq.ParquetFile(tmp_path / "com.parquet").num_row_groups == 5
    reader = parts.PartReader(tmp_path / "com.parquet", tables.TABLES["com"].schema)
    for motion in ("m00", "m02", "m03", "m035", "m05", "m06"):  # m01, m04 passed over
        expected = motions.get(motion, motions["m00"].slice(0, 0))
        assert reader.rows(motion).equals(expected), motion
    assert reader.rows("m99").num_rows == 0


def _runs(results: Path, batch: str) -> dict:
    layout = Layout(results)
    return {stage: read_records([layout.batch_record(stage, batch)]) for stage in STAGES}


def _parts(results: Path, batch: str) -> dict[str, bytes]:
    return {name: Layout(results).table_part(name, batch).read_bytes() for name in PARTITIONED}


def test_a_part_job_reuses_the_rows_of_unchanged_motions(workflow_results: Path, tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """The rows of motions whose tables and manifest are unchanged come from the last part
    (kept beside the outputs, which Snakemake removes first: the workflow's own part job left
    them), streamed; the parts are those of a cold build, also after one motion's table
    changed."""
    results = tmp_path / "results"
    shutil.copytree(workflow_results, results, symlinks=True)
    layout = Layout(results)
    batch = max(p.stem for p in (results / "batches" / "tables").glob("*.json"))
    motions = tuple(read_records([layout.batch_record("ingest", batch)]))
    record = tmp_path / "record.json"
    assert _parts(results, batch) == _parts(workflow_results, batch)
    assert len(motions) > 1 and part_jobs.write_parts(layout, batch, motions, record,
                                                  _runs(results, batch))[1] == len(motions)
    assert _parts(results, batch) == _parts(workflow_results, batch)  # the workflow's parts
    shutil.rmtree(results / "reports" / "parts.known")  # cold
    monkeypatch.setattr(parts, "GROUP_ROWS", 5000)  # motions span several row groups
    assert part_jobs.write_parts(layout, batch, motions, record, _runs(results, batch))[1] == 0
    cold = _parts(results, batch)
    groups = pq.ParquetFile(layout.table_part("markers", batch))
    ids = [groups.read_row_group(g, columns=["motion_id"])["motion_id"]
           for g in range(groups.num_row_groups)]
    assert any(a[-1] == b[0] for a, b in pairwise(ids))  # a motion across two groups
    read: list[str] = []
    original = pq.read_table
    monkeypatch.setattr(part_jobs.pq, "read_table",
                        lambda path, *a, **k: read.append(Path(path).parent.name)
                        or original(path, *a, **k))
    for name in PARTITIONED:
        layout.table_part(name, batch).unlink()  # as Snakemake does before the job
    unreadable, reused = part_jobs.write_parts(layout, batch, motions, record,
                                               _runs(results, batch))
    assert (unreadable, reused, read) == ([], len(motions), [])
    assert _parts(results, batch) == cold
    edited = motions[len(motions) // 2]
    com = layout.motion_table(edited, "com")
    tables.write_table(str(com), pq.read_table(com).slice(0, 3))
    runs = _runs(results, batch)
    runs["analysis"][edited] = replace(runs["analysis"][edited], outputs={
        **runs["analysis"][edited].outputs, "com.parquet": sha256(com)})
    assert part_jobs.write_parts(layout, batch, motions, record, runs) == ([], len(motions) - 1)
    assert set(read) == {edited}
    warm = _parts(results, batch)
    shutil.rmtree(results / "reports" / "parts.known")
    part_jobs.write_parts(layout, batch, motions, record, runs)  # cold: no known parts
    assert _parts(results, batch) == warm != cold
