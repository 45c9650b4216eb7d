"""Query benchmark: index build time and latency of a boolean tag query on synthetic motions.

Writes ``--motions`` synthetic motions (default 1,000,000; 10,000,000 fit in 23 GB) with
``--tags`` tags each (default 8), drawn with a fixed seed from the project's tree (leaves and
inner nodes alike), as the published Parquet tables, builds the index from them with
:func:`motiondb.db.index.build_index` (timed: wall-clock seconds, process CPU seconds, peak
resident memory of the process so far), then times a 5-term boolean query with subtree terms
``--runs`` times on a read-only connection, each run (parse, resolve, compile, execute, fetch) as

- ``matching_ids``: :func:`motiondb.db.search.matching_ids`, all matching ids (sorted) as an
  Arrow array;
- ``motion_ids``: :func:`motiondb.db.search.motion_ids`, the same as a list of Python strings;
- ``matching set``: :func:`motiondb.db.search.matching_keys`, the matches as motion keys only;
- the same three with the previous SQL shape as the baseline: ``tag_bits_<w>`` UBIGINT columns
  (bit ``k % 64`` of column ``k // 64`` for node ``k`` and its ancestors) in one row per motion,
  tested row by row (``SELECT motion_id ... WHERE (tag_bits_1 & ?) <> 0 AND ... ORDER BY
  motion_key``, fetched as Arrow, as a list with ``fetchall``, or counted), in a table built
  beside the index from the same data;

interleaved run by run, and reports p50 and p95 of the wall-clock latency, p50 of the process
CPU time (what a busy machine does not inflate as much), and the baseline / new ratios. The
search reads every id once per connection; the first query on a new connection, which pays
for that, is timed on its own. The process is pinned to one core (``bench.__main__``) and
DuckDB runs as many threads as the process has CPUs. The results are checked against a NumPy
evaluation of the query.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from motiondb.db import index, tables
from motiondb.db.query import (
    And,
    Expr,
    Not,
    Or,
    Tag,
    compile_query,
    parse,
)
from motiondb.db.search import matching_ids, matching_keys, motion_ids
from motiondb.resources import PROJECT_ROOT
from motiondb.taxonomy import Tree, load_tree

QUERY = "locomotion/bipedal AND (forward OR backward) AND NOT slow OR sport/kick"
TARGET_P50_MS = 50.0
SEED = 5
BASELINE_BITS = 64


def synthetic_tables(folder: Path, tree: Tree, motions: int, tags: int) -> np.ndarray:
    """Write the tables of ``motions`` tagged motions; returns their node indices.

    Each motion draws ``tags`` nodes with replacement; repeats are dropped from motion_tags.
    Motion ``i`` is ``m<i>`` with at least 7 digits, so the ids sort as their numbers.
    """
    rng = np.random.default_rng(SEED)
    keys = np.sort(rng.integers(0, len(tree), (motions, tags), dtype=np.int32), axis=1)
    first = np.ones(keys.shape, bool)
    first[:, 1:] = keys[:, 1:] != keys[:, :-1]
    digits = pc.cast(pa.array(np.arange(motions)), pa.string())
    width = max(7, len(str(motions - 1)))
    ids = pc.binary_join_element_wise("m", pc.utf8_lpad(digits, width, "0"), "")
    node_ids = pa.array([node.id for node in tree.nodes], pa.string())
    n = motions
    columns = {
        "motions": {
            "motion_id": ids,
            "status": pa.repeat(pa.scalar("ok"), n),
            "duration_s": rng.uniform(1, 30, n),
            "n_subjects": np.ones(n, np.int32),
            "has_video": rng.random(n) < 0.5,
            "has_force": rng.random(n) < 0.2,
            "has_imu": rng.random(n) < 0.1,
        },
        "motion_tags": {
            "motion_id": ids.take(np.nonzero(first)[0]),
            "node_id": node_ids.take(keys[first]),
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


def baseline_table(con: duckdb.DuckDBPyConnection, db: Path, tree: Tree) -> None:
    """``baseline_motions(motion_key, motion_id, tag_bits_<w>)`` of the index at ``db``: the
    previous search layout, one row per motion with its tag closure bits (the OR of its tags'
    own bits and their ancestors')."""
    con.execute("ATTACH ? AS idx (READ_ONLY)", [str(db)])
    words = range(-(-len(tree) // BASELINE_BITS))
    masks = ",\n".join(
        f"coalesce(bit_or(1::UBIGINT << (a.node_key % {BASELINE_BITS})) FILTER "
        f"(WHERE a.node_key // {BASELINE_BITS} = {w}), 0)::UBIGINT AS tag_bits_{w}"
        for w in words
    )
    bits = ",\n".join(
        f"coalesce(bit_or(k.tag_bits_{w}), 0)::UBIGINT AS tag_bits_{w}" for w in words
    )
    con.execute(f"""
        CREATE TABLE baseline_motions AS
        WITH k AS (
            SELECT c.descendant AS node_id, {masks}
            FROM idx.tree_closure AS c JOIN idx.tree_nodes AS a ON a.node_id = c.ancestor
            GROUP BY c.descendant
        )
        SELECT m.motion_key, any_value(m.motion_id) AS motion_id, {bits}
        FROM idx.search_motions AS m
        LEFT JOIN idx.motion_tags AS t ON t.motion_id = m.motion_id
        LEFT JOIN k ON k.node_id = t.node_id
        GROUP BY m.motion_key ORDER BY m.motion_key
    """)
    con.execute("DETACH idx")


def baseline_condition(expr: Expr, keys: dict[str, int], params: list[int]) -> str:
    """The previous compiler's SQL condition of a tag-only query over ``baseline_motions``."""
    if isinstance(expr, Tag):
        word, bit = divmod(keys[expr.node_id], BASELINE_BITS)
        params.append(1 << bit)
        return f"(m.tag_bits_{word} & ?::UBIGINT) <> 0"
    if isinstance(expr, Not):
        return f"NOT ({baseline_condition(expr.operand, keys, params)})"
    if not isinstance(expr, And | Or):
        raise TypeError(f"the baseline compiles tags only, not {expr!r}")
    joiner = " AND " if isinstance(expr, And) else " OR "
    return "(" + joiner.join(baseline_condition(e, keys, params) for e in expr.operands) + ")"


def baseline_query(
    con: duckdb.DuckDBPyConnection, tree: Tree, fetch: str
) -> pa.Array | list[str] | int:
    """QUERY the previous way: the sorted ids as an Arrow array (``fetch`` "arrow") or a list
    ("list"), or the number of matches ("count")."""
    params: list[int] = []
    condition = baseline_condition(
        parse(QUERY, tree), {n.id: k for k, n in enumerate(tree.nodes)}, params
    )
    if fetch == "count":
        sql = f"SELECT count(*) FROM baseline_motions AS m WHERE {condition}"
        [(count,)] = con.execute(sql, params).fetchall()
        return count
    sql = f"SELECT m.motion_id FROM baseline_motions AS m WHERE {condition} ORDER BY m.motion_key"
    if fetch == "arrow":
        return con.sql(sql, params=params).to_arrow_table().column(0).combine_chunks()
    return [row[0] for row in con.execute(sql, params).fetchall()]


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


def _timed(run: Callable[[], object]) -> tuple[float, float]:
    """Wall-clock and process CPU milliseconds of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return 1000 * (time.perf_counter() - wall), 1000 * (time.process_time() - cpu)


def _peak_rss_gb() -> float:
    """The largest resident memory of this process so far, in GB (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9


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
    threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    with tempfile.TemporaryDirectory(prefix="bench-query-") as tmp:
        folder = Path(tmp) / "tables"
        folder.mkdir()
        began = time.perf_counter()
        keys = synthetic_tables(folder, tree, args.motions, args.tags)
        written, tables_rss = time.perf_counter() - began, _peak_rss_gb()
        db = Path(tmp) / "index" / "motiondb.duckdb"
        paths = {name: folder / f"{name}.parquet" for name in index.SEARCH_INPUTS}
        began, build_cpu = time.perf_counter(), time.process_time()
        index.build_index(paths, tree, db)
        build_s, build_cpu = time.perf_counter() - began, time.process_time() - build_cpu
        build_rss, size_mb = _peak_rss_gb(), db.stat().st_size / 1e6
        with index.connect(db) as con:
            stored = index.index_tree(con)
            con.execute(f"SET threads = {threads}")
            first = _timed(lambda: matching_ids(con, QUERY, stored))
        with index.connect(db) as con, duckdb.connect(str(Path(tmp) / "baseline.duckdb")) as old:
            for connection in (con, old):
                connection.execute(f"SET threads = {threads}")
            baseline_table(old, db, stored)
            cases: dict[str, Callable[[], object]] = {
                "matching_ids": lambda: matching_ids(con, QUERY, stored),
                "motion_ids": lambda: motion_ids(con, QUERY, stored),
                "matching set": lambda: matching_keys(con, compile_query(QUERY, stored)),
                "baseline matching_ids": lambda: baseline_query(old, stored, "arrow"),
                "baseline motion_ids": lambda: baseline_query(old, stored, "list"),
                "baseline matching set": lambda: baseline_query(old, stored, "count"),
            }
            found = motion_ids(con, QUERY, stored)  # warm-up, and the checks
            agree = (
                found == baseline_query(old, stored, "list")
                and matching_ids(con, QUERY, stored).equals(baseline_query(old, stored, "arrow"))
                and len(matching_keys(con, compile_query(QUERY, stored))) == len(found)
                and baseline_query(old, stored, "count") == len(found)
            )
            times: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
            for _ in range(args.runs):
                for name, run in cases.items():
                    times[name].append(_timed(run))
    expected = brute_force(tree, keys)
    rows = int(np.count_nonzero(np.diff(keys, axis=1)) + len(keys))
    p50 = {name: statistics.median(w for w, _ in t) for name, t in times.items()}
    p95 = {name: float(np.percentile([w for w, _ in t], 95)) for name, t in times.items()}
    cpu = {name: statistics.median(c for _, c in t) for name, t in times.items()}
    correct = agree and len(found) == expected and found == sorted(found)
    passed = p50["matching_ids"] < TARGET_P50_MS
    lines = [
        "# Query benchmark",
        "",
        f"- {args.motions:,} synthetic motions × {args.tags} tags ({args.motions * args.tags:,} "
        f"drawn, {rows:,} motion_tags rows) from the {len(tree)}-node tree, seed {SEED}; "
        f"{pinning}; DuckDB {threads} thread{'s' if threads != 1 else ''} "
        "(the CPUs the process may use)",
        "- load average " + " / ".join(f"{v:.1f}" for v in os.getloadavg()) + " (1 / 5 / 15 min)",
        f"- query: `{QUERY}` → {len(found):,} motions (NumPy brute force: {expected:,}; "
        "new, baseline and brute force " + ("agree" if correct else "DIFFER") + ")",
        "",
        "| figure | value |",
        "|---|--:|",
        f"| writing the Parquet tables (s) | {written:.1f} |",
        f"| index build (s) | {build_s:.1f} |",
        f"| index build, process CPU (s) | {build_cpu:.1f} |",
        f"| peak resident memory after the tables / after the build (GB) | {tables_rss:.1f} / "
        f"{build_rss:.1f} |",
        f"| index size (MB) | {size_mb:.0f} |",
        f"| first matching_ids on a new connection, reading every id (ms) | {first[0]:.0f} |",
        "",
        f"| query ({args.runs} runs each, interleaved) | p50 ms | p95 ms | CPU p50 ms "
        "| baseline / new (p50) |",
        "|---|--:|--:|--:|--:|",
    ]
    for name in cases:
        base = f"baseline {name}"
        ratio = f"{p50[base] / p50[name]:.1f}×" if base in p50 else ""
        lines.append(f"| {name} | {p50[name]:.1f} | {p95[name]:.1f} | {cpu[name]:.1f} | {ratio} |")
    lines += [
        "",
        f"Target p50 < {TARGET_P50_MS:g} ms (matching_ids, all matching ids): "
        f"{'PASS' if passed else 'MISS'} ({p50['matching_ids']:.1f} ms wall, "
        f"{cpu['matching_ids']:.1f} ms CPU)",
    ]
    text = "\n".join(lines)
    print(text, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + "\n", encoding="utf-8")
    if not correct:
        return 1
    return 1 if args.strict and not passed else 0
