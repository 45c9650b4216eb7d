"""Query benchmark: index build time and latency of a boolean tag query on synthetic motions.

Writes ``--motions`` synthetic motions (default 1,000,000) with ``--tags`` distinct tags each
(default 8), drawn with a fixed seed from the project's tree (leaves and inner nodes alike), as
the published Parquet tables, builds the index from them with :func:`motiondb.index.build_index`
(timed: wall-clock seconds), then runs a 5-term boolean query with subtree terms through
:func:`motiondb.query.motion_ids` (parse, resolve, compile, execute, fetch the ids) ``--runs``
times on a read-only connection and reports the p50 and p95 latency. The process is pinned to
one core (``bench.__main__``) and DuckDB runs one thread. The ids are checked against a NumPy
evaluation of the same query on the generated tags.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa

from motiondb import index, tables
from motiondb.paths import PROJECT_ROOT
from motiondb.query import motion_ids
from motiondb.taxonomy import Tree, load_tree

QUERY = "locomotion/bipedal AND (forward OR backward) AND NOT slow OR sport/kick"
TARGET_P50_MS = 50.0
SEED = 5


def synthetic_tables(folder: Path, tree: Tree, motions: int, tags: int) -> np.ndarray:
    """Write the tables of ``motions`` tagged motions; returns their node indices.

    Each motion draws ``tags`` nodes with replacement; repeats are dropped from motion_tags.
    """
    rng = np.random.default_rng(SEED)
    keys = np.sort(rng.integers(0, len(tree), (motions, tags), dtype=np.int32), axis=1)
    first = np.ones(keys.shape, bool)
    first[:, 1:] = keys[:, 1:] != keys[:, :-1]
    ids = np.char.add("m", np.char.zfill(np.arange(motions).astype(str), 7))
    node_ids = np.array([node.id for node in tree.nodes])
    n = motions
    columns = {
        "motions": {
            "motion_id": ids,
            "status": np.full(n, "ok"),
            "duration_s": rng.uniform(1, 30, n),
            "n_subjects": np.ones(n, np.int32),
            "has_video": rng.random(n) < 0.5,
            "has_force": rng.random(n) < 0.2,
            "has_imu": rng.random(n) < 0.1,
        },
        "motion_tags": {
            "motion_id": np.repeat(ids, tags)[first.ravel()],
            "node_id": node_ids[keys[first]],
        },
    }
    for name in index.SEARCH_INPUTS:
        schema = tables.TABLES[name].schema
        given = columns.get(name, {})
        rows = len(next(iter(given.values()))) if given else 0
        arrays = [
            pa.array(given[f.name], f.type) if f.name in given else pa.nulls(rows, f.type)
            for f in schema
        ]
        tables.write_table(
            str(folder / f"{name}.parquet"), pa.Table.from_arrays(arrays, schema=schema)
        )
    return keys


def brute_force(tree: Tree, keys: np.ndarray) -> int:
    """Number of motions matching QUERY, evaluated with NumPy on the node indices."""
    position = {node.id: k for k, node in enumerate(tree.nodes)}

    def under(node: str) -> np.ndarray:
        subtree = np.zeros(len(tree), bool)
        subtree[[position[d] for d in tree.descendants(node)]] = True
        return subtree[keys].any(axis=1)

    hit = (under("bipedal") & (under("forward") | under("backward")) & ~under("slow")) | under(
        "kick"
    )
    return int(hit.sum())


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the query benchmark; print the figures and write them to a file."""
    parser = argparse.ArgumentParser(
        prog="python -m bench query", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--motions", type=int, default=1_000_000, help="synthetic motions")
    parser.add_argument("--tags", type=int, default=8, help="tags per motion")
    parser.add_argument("--runs", type=int, default=50, help="timed query runs")
    parser.add_argument("--strict", action="store_true", help="exit 1 when the target is missed")
    parser.add_argument("--out", type=Path, default=PROJECT_ROOT / "results" / "bench" / "query.md")
    args = parser.parse_args(list(argv))

    tree = load_tree()
    with tempfile.TemporaryDirectory(prefix="bench-query-") as tmp:
        folder = Path(tmp) / "tables"
        folder.mkdir()
        began = time.perf_counter()
        keys = synthetic_tables(folder, tree, args.motions, args.tags)
        written = time.perf_counter() - began
        db = Path(tmp) / "index" / "motiondb.duckdb"
        paths = {name: folder / f"{name}.parquet" for name in index.SEARCH_INPUTS}
        began = time.perf_counter()
        index.build_index(paths, tree, db)
        build_s = time.perf_counter() - began
        size_mb = db.stat().st_size / 1e6
        with index.connect(db) as con:
            con.execute("SET threads = 1")
            stored = index.index_tree(con)
            found = motion_ids(con, QUERY, stored)  # warm-up, and the check
            times = []
            for _ in range(args.runs):
                began = time.perf_counter()
                motion_ids(con, QUERY, stored)
                times.append(1000 * (time.perf_counter() - began))
    expected = brute_force(tree, keys)
    rows = int(np.count_nonzero(np.diff(keys, axis=1)) + len(keys))
    p50 = statistics.median(times)
    p95 = float(np.percentile(times, 95))
    passed = p50 < TARGET_P50_MS
    lines = [
        "# Query benchmark",
        "",
        f"- {args.motions:,} synthetic motions × {args.tags} tags ({args.motions * args.tags:,} "
        f"drawn, {rows:,} motion_tags rows) from the {len(tree)}-node tree, seed {SEED}; "
        f"{pinning}; DuckDB 1 thread",
        "- load average " + " / ".join(f"{v:.1f}" for v in os.getloadavg()) + " (1 / 5 / 15 min)",
        f"- query: `{QUERY}` → {len(found):,} motions (NumPy brute force: {expected:,}: "
        + ("equal" if len(found) == expected else "DIFFERENT")
        + ")",
        "",
        "| figure | value |",
        "|---|--:|",
        f"| writing the Parquet tables (s) | {written:.1f} |",
        f"| index build (s) | {build_s:.1f} |",
        f"| index size (MB) | {size_mb:.0f} |",
        f"| query latency p50 (ms, {args.runs} runs) | {p50:.1f} |",
        f"| query latency p95 (ms) | {p95:.1f} |",
        "",
        f"Target p50 < {TARGET_P50_MS:g} ms: {'PASS' if passed else 'MISS'} ({p50:.1f} ms)",
    ]
    text = "\n".join(lines)
    print(text, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + "\n", encoding="utf-8")
    if len(found) != expected:
        return 1
    return 1 if args.strict and not passed else 0
