"""The dataset tables reuse the last build's rows of every motion whose key is unchanged."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from motiondb.db import catalog
from motiondb.db.catalog import MOTION_TABLES, KnownRows, build_tables, known_rows
from motiondb.db.tables import write_table
from motiondb.jobs.batches import read_records
from motiondb.jobs.describe import read_descriptions
from motiondb.jobs.tables import read_known_rows, write_known
from motiondb.layout import DESCRIBE, STAGES, Layout
from motiondb.raw.loader import load_dataset_info
from motiondb.taxonomy import load_tree


def _parquet(table: pa.Table, folder: Path) -> bytes:
    """The bytes of a table as the tables job writes it."""
    path = folder / "table.parquet"
    write_table(str(path), table)
    return path.read_bytes()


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
                                        tmp_path: Path) -> None:
    cold, failures, keys = build_tables(**inputs)
    edited = dict(inputs["descriptions"])
    edited["walk_fast"] = replace(edited["walk_fast"], comment="Edited comment.")
    built = []
    original = catalog._built_rows
    monkeypatch.setattr(catalog, "_built_rows",
                        lambda layout, motion, *a: built.append(motion) or original(layout,
                                                                                    motion, *a))
    again, again_failures, again_keys = build_tables(
        **inputs, known=known_rows(keys, {n: cold[n] for n in MOTION_TABLES}))
    assert built == [] and again_keys == keys and again_failures == failures
    assert all(again[n].equals(cold[n]) for n in cold)
    warm, _, warm_keys = build_tables(**{**inputs, "descriptions": edited},
                                      known=known_rows(keys, cold))
    assert built == ["walk_fast"] and warm_keys["walk_fast"] != keys["walk_fast"]
    monkeypatch.setattr(catalog, "_built_rows", original)
    fresh, _, _ = build_tables(**{**inputs, "descriptions": edited})
    assert all(warm[n].equals(fresh[n]) for n in fresh)
    assert all(_parquet(warm[n], tmp_path) == _parquet(fresh[n], tmp_path) for n in fresh)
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
    assert all(known.tables[n].equals(pq.read_table(source.table(n))) for n in MOTION_TABLES)
    motions = pq.read_table(layout.known_table("motions"))
    pq.write_table(motions.drop_columns(["comment"]), layout.known_table("motions"))
    assert read_known_rows(layout) == KnownRows()
    layout.known_table("motions").write_bytes(source.table("motions").read_bytes())
    assert read_known_rows(layout).keys == keys
    layout.tables_state.write_text("{garbled")
    assert read_known_rows(layout) == KnownRows()
