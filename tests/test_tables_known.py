"""The dataset tables reuse the last build's rows of every motion whose key is unchanged."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from motiondb.db import catalog, parts
from motiondb.db.catalog import MOTION_TABLES, KnownRows, build_tables, known_rows
from motiondb.jobs.batches import read_records
from motiondb.jobs.describe import read_descriptions
from motiondb.jobs.tables import read_known_rows, write_known
from motiondb.layout import DESCRIBE, STAGES, Layout
from motiondb.raw.loader import load_dataset_info
from motiondb.taxonomy import load_tree


def _build(inputs: dict, folder: Path, **options: object) -> tuple[dict, list, dict]:
    """build_tables into ``folder``: every table (as read back), the failures, the keys."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = {name: folder / f"{name}.parquet" for name in MOTION_TABLES}
    built, failures, keys = build_tables(**{**inputs, **options}, paths=paths)
    return {**built, **{n: pq.read_table(p) for n, p in paths.items()}}, failures, keys


def _bytes(folder: Path) -> dict[str, bytes]:
    return {name: (folder / f"{name}.parquet").read_bytes() for name in MOTION_TABLES}


@pytest.fixture(scope="module")
def inputs(workflow_results: Path) -> dict:
    layout = Layout(workflow_results)
    batches = sorted(p.stem for p in (workflow_results / "batches" / "ingest").glob("*.json"))
    raw = workflow_results / "sample"
    return {
        "raw_root": raw, "results_root": workflow_results, "info": load_dataset_info(raw),
        "runs": {s: read_records([layout.batch_record(s, b) for b in batches]) for s in STAGES},
        "descriptions": read_descriptions([layout.batch_record(DESCRIBE, b) for b in batches]),
        "unreadable": {},
        "fit_summary": pa.concat_tables([pq.read_table(layout.table_part("fit_summary", b))
                                         for b in batches]),
        "tree": load_tree(),
    }


def test_known_rows_give_the_cold_build(inputs: dict, monkeypatch: pytest.MonkeyPatch,
                                        tmp_path: Path, workflow_results: Path) -> None:
    cold, failures, keys = _build(inputs, tmp_path / "cold")
    layout = Layout(workflow_results)
    assert all(cold[n].equals(pq.read_table(layout.table(n))) for n in MOTION_TABLES)
    edited = dict(inputs["descriptions"])
    edited["walk_fast"] = replace(edited["walk_fast"], comment="Edited comment.")
    built = []
    original = catalog._built_rows
    monkeypatch.setattr(catalog, "_built_rows",
                        lambda layout, motion, *a: built.append(motion) or original(layout,
                                                                                    motion, *a))
    known = known_rows(keys, {n: tmp_path / "cold" / f"{n}.parquet" for n in MOTION_TABLES})
    again, again_failures, again_keys = _build(inputs, tmp_path / "again", known=known)
    assert built == [] and again_keys == keys and again_failures == failures
    assert all(again[n].equals(cold[n]) for n in cold)
    assert _bytes(tmp_path / "again") == _bytes(tmp_path / "cold")
    monkeypatch.setattr(catalog, "FLUSH_MOTIONS", 3)  # rows built again made Arrow 3 at a time
    monkeypatch.setattr(parts, "GROUP_ROWS", 50)  # known rows read across row groups
    _build(inputs, tmp_path / "small")
    assert pq.ParquetFile(tmp_path / "small" / "files.parquet").num_row_groups > 2
    built.clear()
    warm, _, warm_keys = _build({**inputs, "descriptions": edited}, tmp_path / "warm",
                                known=known_rows(keys, {n: tmp_path / "small" / f"{n}.parquet"
                                                        for n in MOTION_TABLES}))
    assert built == ["walk_fast"] and warm_keys["walk_fast"] != keys["walk_fast"]
    monkeypatch.setattr(catalog, "_built_rows", original)
    fresh, _, _ = _build({**inputs, "descriptions": edited}, tmp_path / "fresh")
    assert all(warm[n].equals(fresh[n]) for n in fresh)
    assert _bytes(tmp_path / "warm") == _bytes(tmp_path / "fresh")
    comments = fresh["motions"].to_pandas().set_index("motion_id").comment
    assert comments["walk_fast"] == "Edited comment."


def test_known_rows_outlive_the_removal_of_the_jobs_outputs(workflow_results: Path,
                                                             tmp_path: Path) -> None:
    """Snakemake removes a job's outputs (the dataset tables) before it runs: the tables job
    keeps its own links to what it wrote, so the next job still reuses the rows. Rows of other
    columns (an older MotionDB) or a garbled state make every motion's rows again."""
    results = tmp_path / "results"
    (results / "tables").mkdir(parents=True)
    layout, source = Layout(results), Layout(workflow_results)
    for name in MOTION_TABLES:
        layout.table(name).write_bytes(source.table(name).read_bytes())
    keys = json.loads(source.tables_state.read_text())["motions"]
    write_known(layout, keys)
    for name in MOTION_TABLES:
        layout.table(name).unlink()  # as Snakemake does before the next tables job
    known = read_known_rows(layout)
    assert known.keys == keys and len(keys) == 14
    readers = known.readers()
    assert set(readers) == set(MOTION_TABLES)
    assert all(pa.concat_tables(readers[n].rows(m) for m in sorted(keys)).equals(
        pq.read_table(source.table(n))) for n in MOTION_TABLES)
    motions = pq.read_table(layout.known_table("motions"))
    pq.write_table(motions.drop_columns(["comment"]), layout.known_table("motions"))
    assert read_known_rows(layout).readers() == {}
    layout.known_table("motions").write_bytes(source.table("motions").read_bytes())
    assert set(read_known_rows(layout).readers()) == set(MOTION_TABLES)
    layout.tables_state.write_text("{garbled")
    assert read_known_rows(layout) == KnownRows()
