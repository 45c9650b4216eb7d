"""The DuckDB index: the published tables, the motion description tree and the search tables.

One file (``results/index/motiondb.duckdb``) built from ``results/tables/*.parquet`` and the
tree. It holds

- every Parquet table under its own name: the per-frame tables (:func:`is_viewed`) as views
  that read ``../tables/<name>.parquet`` relative to the index file (open it with :func:`connect`,
  which sets DuckDB's ``file_search_path`` to the index's folder), all others copied as tables,
  sorted by their primary key, with the table and column descriptions of
  :mod:`motiondb.tables` as comments;
- ``tree_nodes`` (node_key = position in depth-first order, node_id, label, parent_id, path,
  depth, description, synonyms, kit_id, last_key: the node's subtree is the keys
  ``node_key..last_key``) and ``tree_closure(ancestor, descendant, depth)``;
- the search tables the query compiler (:mod:`motiondb.query`) reads: ``search_motions`` (one
  row per motion: ``motion_key``, its rank by id, and the other motion facets),
  ``search_subjects`` and ``search_objects`` (subject and object facets by ``motion_key``),
  ``search_pages`` (a row per page of :data:`~motiondb.query.PAGE_BITS` motion keys, with
  ``BIT`` strings of a bit per motion: ``all_bits`` set for every motion, ``no_bits`` for none,
  ``has_video``, ``has_force``, ``has_imu``, and ``tag_<n>`` for the motions tagged with the
  tree's node ``n`` or a node below it) and ``search_rows`` (the ``motions`` rows by
  ``motion_key`` with the full paths of their own tags as ``tags``);
- macros ``motions_under(term)`` (motion ids tagged at or below the node with this full path or
  id) and ``subtree(term)`` (the node ids of that subtree);
- ``index_info(key, value)``: format, version, whether facets are available.

The same tree and search tables can be built in memory from an annotation table alone
(:func:`annotations_database`), so queries run on any tree and annotations without a workflow.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from motiondb.errors import InputError
from motiondb.query import FACETS, PAGE_BITS
from motiondb.tables import TABLES
from motiondb.taxonomy import Node, TaxonomyError, Tree

__all__ = [
    "DEFAULT_INDEX",
    "FORMAT",
    "VERSION",
    "annotations_database",
    "build_index",
    "connect",
    "has_facets",
    "index_tree",
    "is_viewed",
    "load_annotations",
]

FORMAT = "motiondb-index"
VERSION = 2
DEFAULT_INDEX = Path("results") / "index" / "motiondb.duckdb"
PER_FRAME_KEYS = frozenset({"frame", "sample"})
"""A table whose primary key has one of these columns is per frame or sample: large."""

SEARCH_INPUTS = (
    "fit_summary",
    "institutions",
    "motion_objects",
    "motion_subjects",
    "motion_tags",
    "motions",
    "objects",
    "projects",
    "subjects",
)
"""Tables the search tables are made from (required to build an index)."""
HAS = FACETS["has"].choices
"""The ``has:`` facet's values, each a ``has_<value>`` column of motions and of search_pages."""


def build_index(tables: Mapping[str, str | Path], tree: Tree, out: str | Path) -> None:
    """Build the index file ``out`` from Parquet tables (name -> file) and the tree.

    Built in a temporary file beside ``out`` and renamed into place, so ``out`` is either the
    previous index or the complete new one. InputError names a missing table, an unreadable
    Parquet file or a motion tag that is not a node of the tree.
    """
    out = Path(out)
    missing = [name for name in SEARCH_INPUTS if name not in tables]
    if missing:
        raise InputError(out, f"cannot build the index without the tables {missing}")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.{os.getpid()}.tmp"
    _remove(tmp)
    try:
        con = duckdb.connect(str(tmp))
        try:
            con.execute("SET threads = 1")  # one writer thread: a deterministic file layout
            con.execute("SET file_search_path = ?", [str(out.parent.resolve())])
            for name in sorted(tables):
                _add_table(con, name, Path(tables[name]), out.parent)
            _add_tree(con, tree)
            _check_tags(con, tree, Path(tables["motion_tags"]))
            _add_search(con, facets=True)
            con.execute("CHECKPOINT")
        finally:
            con.close()
        os.replace(tmp, out)
    finally:
        _remove(tmp)


def connect(
    path: str | Path = DEFAULT_INDEX, *, read_only: bool = True
) -> duckdb.DuckDBPyConnection:
    """Open an index (read-only by default: any number of processes at once) and check it."""
    path = Path(path)
    if not path.is_file():
        raise InputError(
            path,
            "index not found: build it with the workflow (rule index) or query an "
            "annotation table with --annotations",
        )
    try:
        con = duckdb.connect(str(path), read_only=read_only)
    except duckdb.Error as exc:
        raise InputError(path, f"cannot open the index: {exc}") from None
    try:
        info = dict(con.execute("SELECT key, value FROM index_info").fetchall())
    except duckdb.Error:
        con.close()
        raise InputError(path, "not a MotionDB index (no index_info table)") from None
    if info.get("format") != FORMAT or info.get("version") != str(VERSION):
        con.close()
        raise InputError(
            path,
            f"unsupported index {info.get('format')} version {info.get('version')}; "
            f"expected {FORMAT} version {VERSION}: rebuild it",
        )
    con.execute("SET file_search_path = ?", [str(path.parent.resolve())])
    return con


def is_viewed(name: str) -> bool:
    """Whether a table stays in its Parquet file (a view): per-frame tables and unknown ones."""
    spec = TABLES.get(name)
    return spec is None or bool(PER_FRAME_KEYS & set(spec.primary_key))


def index_tree(con: duckdb.DuckDBPyConnection) -> Tree:
    """The tree stored in an index (same node order, so the same tag bits)."""
    rows = con.execute(
        "SELECT node_id, label, parent_id, description, synonyms, kit_id FROM tree_nodes "
        "ORDER BY node_key"
    ).fetchall()
    nodes = [
        Node(i, label, parent, desc, tuple(syn or ()), kit)
        for i, label, parent, desc, syn, kit in rows
    ]
    return Tree(tuple(nodes), source="index tree_nodes")


def has_facets(con: duckdb.DuckDBPyConnection) -> bool:
    """Whether the database has subject, object and motion data (False for annotations only)."""
    row = con.execute("SELECT value FROM index_info WHERE key = 'facets'").fetchone()
    return row is not None and row[0] == "true"


def load_annotations(
    path: str | Path, tree: Tree, *, id_column: str = "motion_id", tags_column: str = "tags"
) -> list[tuple[str, str]]:
    """(motion id, node id) pairs of an annotation CSV, sorted, every tag resolved in ``tree``.

    A row has a motion id and a cell of tags (path, path suffix or label) separated by ``;``;
    a motion may span several rows and a row may have no tags. InputError names the line.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            columns = reader.fieldnames or []
            for column in (id_column, tags_column):
                if column not in columns:
                    raise InputError(
                        path, f"no column {column!r}; the columns are {', '.join(columns)}"
                    )
            pairs: set[tuple[str, str]] = set()
            motions: set[str] = set()
            for row in reader:
                line = reader.line_num
                motion = (row[id_column] or "").strip()
                if not motion:
                    raise InputError(path, f"empty {id_column!r}", field=f"line {line}")
                motions.add(motion)
                for term in (row[tags_column] or "").split(";"):
                    if not term.strip():
                        continue
                    try:
                        pairs.add((motion, tree.resolve(term)))
                    except TaxonomyError as exc:
                        raise InputError(
                            path, f"tag {term.strip()!r}: {exc.problem}", field=f"line {line}"
                        ) from None
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(path, f"cannot read the CSV file: {exc}") from None
    untagged = motions - {m for m, _ in pairs}
    return sorted(pairs | {(m, "") for m in untagged})


def annotations_database(
    tree: Tree, annotations: Iterable[tuple[str, str]]
) -> duckdb.DuckDBPyConnection:
    """An in-memory database with the tree and search tables of (motion id, node id) pairs.

    A pair with an empty node id adds an untagged motion. Facets are not available (the
    index_info says so and the query compiler rejects them).
    """
    pairs = sorted(set(annotations))
    unknown = sorted({node for _, node in pairs if node and node not in tree})
    if unknown:
        raise InputError(None, f"annotations name node ids not in the tree: {unknown}")
    con = duckdb.connect(":memory:")
    motions = sorted({m for m, _ in pairs})
    base = {name: TABLES[name].schema.empty_table() for name in SEARCH_INPUTS}
    base["motions"] = pa.table(
        {
            f.name: pa.array(
                motions
                if f.name == "motion_id"
                else ["ok"] * len(motions)
                if f.name == "status"
                else [None] * len(motions),
                f.type,
            )
            for f in TABLES["motions"].schema
        },
        schema=TABLES["motions"].schema,
    )
    tagged = [(m, n) for m, n in pairs if n]
    base["motion_tags"] = pa.table(
        {"motion_id": [m for m, _ in tagged], "node_id": [n for _, n in tagged]},
        schema=TABLES["motion_tags"].schema,
    )
    for name, table in sorted(base.items()):
        con.register("_arrow", table)
        con.execute(f'CREATE TABLE "{name}" AS SELECT * FROM _arrow')
        con.unregister("_arrow")
    _add_tree(con, tree)
    _add_search(con, facets=False)
    return con


# --- building blocks ----------------------------------------------------------------------------


def _remove(path: Path) -> None:
    for candidate in (path, path.with_name(path.name + ".wal")):
        candidate.unlink(missing_ok=True)


def _literal(text: str) -> str:
    """A SQL string literal of our own text (file paths, descriptions), quotes doubled."""
    return "'" + text.replace("'", "''") + "'"


def _add_table(con: duckdb.DuckDBPyConnection, name: str, parquet: Path, folder: Path) -> None:
    """A view (per-frame tables) or sorted copy of one Parquet table, with its descriptions."""
    try:
        pq.read_schema(parquet)
    except (OSError, pa.ArrowInvalid) as exc:
        raise InputError(parquet, f"cannot read the Parquet table: {exc}") from None
    relative = os.path.relpath(parquet.resolve(), folder.resolve())
    source = f"read_parquet({_literal(relative)})"
    spec = TABLES.get(name)
    if is_viewed(name):
        con.execute(f'CREATE VIEW "{name}" AS SELECT * FROM {source}')
        kind = "VIEW"
    else:
        order = ", ".join(f'"{c}"' for c in spec.primary_key) if spec else "ALL"
        con.execute(f'CREATE TABLE "{name}" AS SELECT * FROM {source} ORDER BY {order}')
        kind = "TABLE"
    if spec is None:
        return
    con.execute(f'COMMENT ON {kind} "{name}" IS {_literal(spec.description)}')
    if kind == "TABLE":
        for column in spec.columns:
            con.execute(
                f'COMMENT ON COLUMN "{name}"."{column.name}" IS {_literal(column.description)}'
            )


def _add_tree(con: duckdb.DuckDBPyConnection, tree: Tree) -> None:
    """tree_nodes, tree_closure and the tree macros."""
    frame = tree.to_frame()
    size = {node.id: len(tree.descendants(node.id)) for node in tree.nodes}
    nodes = pa.table(
        {
            "node_key": pa.array(range(len(tree)), pa.int32()),
            "node_id": frame["node_id"].tolist(),
            "label": frame["label"].tolist(),
            "parent_id": pa.array([n.parent for n in tree.nodes], pa.string()),
            "path": frame["path"].tolist(),
            "depth": pa.array(frame["depth"].tolist(), pa.int32()),
            "description": pa.array([n.description for n in tree.nodes], pa.string()),
            "synonyms": pa.array([list(n.synonyms) for n in tree.nodes], pa.list_(pa.string())),
            "kit_id": pa.array([n.kit_id for n in tree.nodes], pa.int32()),
            "last_key": pa.array(
                [k + size[n.id] - 1 for k, n in enumerate(tree.nodes)], pa.int32()
            ),
        }
    )
    closure = tree.closure()
    edges = pa.table(
        {
            "ancestor": [a for a, _, _ in closure],
            "descendant": [d for _, d, _ in closure],
            "depth": pa.array([k for _, _, k in closure], pa.int32()),
        }
    )
    for name, table in (("tree_nodes", nodes), ("tree_closure", edges)):
        con.register("_arrow", table)
        con.execute(f"CREATE TABLE {name} AS SELECT * FROM _arrow")
        con.unregister("_arrow")
    con.execute(
        "COMMENT ON TABLE tree_nodes IS 'Motion description tree nodes in depth-first "
        "order; the subtree of a node is node_key..last_key.'"
    )
    con.execute(
        "COMMENT ON TABLE tree_closure IS 'Every (ancestor, descendant) pair of the "
        "tree with the number of edges between them (0: the node itself).'"
    )
    con.execute(
        "CREATE MACRO subtree(term) AS TABLE "
        "SELECT c.descendant AS node_id FROM tree_closure AS c "
        "JOIN tree_nodes AS a ON a.node_id = c.ancestor "
        "WHERE a.path = term OR a.node_id = term ORDER BY c.descendant"
    )
    con.execute(
        "CREATE MACRO motions_under(term) AS TABLE "
        "SELECT DISTINCT t.motion_id FROM motion_tags AS t "
        "JOIN tree_closure AS c ON c.descendant = t.node_id "
        "JOIN tree_nodes AS a ON a.node_id = c.ancestor "
        "WHERE a.path = term OR a.node_id = term ORDER BY t.motion_id"
    )


def _check_tags(con: duckdb.DuckDBPyConnection, tree: Tree, source: Path) -> None:
    unknown = con.execute(
        "SELECT DISTINCT t.node_id FROM motion_tags AS t ANTI JOIN tree_nodes AS n "
        "ON n.node_id = t.node_id ORDER BY 1"
    ).fetchall()
    if unknown:
        ids = [row[0] for row in unknown]
        raise InputError(source, f"motion tags name node ids not in the tree {tree.source}: {ids}")


def _number(column: str) -> str:
    """A float column with NaN as NULL, so that a missing value never compares true."""
    return f"CASE WHEN isnan({column}) THEN NULL ELSE {column} END"


def _add_search(con: duckdb.DuckDBPyConnection, *, facets: bool) -> None:
    """search_rows, search_motions, search_pages, search_subjects, search_objects, index_info."""
    con.execute("""
        CREATE TEMP TABLE _keyed AS
        SELECT (row_number() OVER (ORDER BY motion_id) - 1)::INTEGER AS motion_key, *
        FROM motions
    """)
    con.execute("""
        CREATE TEMP TABLE _tagged AS
        SELECT m.motion_key, n.node_key, n.path
        FROM motion_tags AS t
        JOIN _keyed AS m ON m.motion_id = t.motion_id
        JOIN tree_nodes AS n ON n.node_id = t.node_id
    """)
    con.execute("""
        CREATE TABLE search_rows AS
        SELECT m.*, coalesce(p.tags, []::VARCHAR[]) AS tags
        FROM _keyed AS m LEFT JOIN (
            SELECT motion_key, list(path ORDER BY path) AS tags FROM _tagged GROUP BY motion_key
        ) AS p ON p.motion_key = m.motion_key
        ORDER BY m.motion_key
    """)
    con.execute(f"""
        CREATE TABLE search_motions AS
        WITH fit AS (
            SELECT motion_id,
                   CASE WHEN bool_or(mean_error_m IS NULL OR isnan(mean_error_m)) THEN NULL
                        ELSE max(mean_error_m) END AS fit_error_m
            FROM fit_summary GROUP BY motion_id
        )
        SELECT mo.motion_key, mo.motion_id, {_number("mo.duration_s")} AS duration_s,
               mo.n_subjects, mo.institution_id, i.name AS institution_name,
               mo.project_id, p.name AS project_name, f.fit_error_m
        FROM _keyed AS mo
        LEFT JOIN institutions AS i ON i.institution_id = mo.institution_id
        LEFT JOIN projects AS p ON p.project_id = mo.project_id
        LEFT JOIN fit AS f ON f.motion_id = mo.motion_id
        ORDER BY mo.motion_key
    """)
    page = f"(m.motion_key // {PAGE_BITS})::INTEGER"
    bits = f"bitstring_agg((m.motion_key % {PAGE_BITS})::INTEGER, 0, {PAGE_BITS - 1})"
    con.execute(f"""
        CREATE TEMP TABLE _tag_pages AS
        SELECT c.node_key, {page} AS page, {bits} AS bits
        FROM _tagged AS m JOIN (
            SELECT a.node_key, d.node_key AS descendant FROM tree_closure
            JOIN tree_nodes AS a ON a.node_id = ancestor
            JOIN tree_nodes AS d ON d.node_id = descendant
        ) AS c ON c.descendant = m.node_key
        GROUP BY c.node_key, page
    """)
    nodes = range(con.execute("SELECT count(*) FROM tree_nodes").fetchone()[0])
    tags = ", ".join(f'coalesce(t."{n}", u.no_bits) AS tag_{n}' for n in nodes)
    con.execute(f"""
        CREATE TABLE search_pages AS
        WITH u AS (
            SELECT {page} AS page, {bits} AS all_bits, bitstring('0', {PAGE_BITS}) AS no_bits,
                   {", ".join(f"{bits} FILTER (WHERE m.has_{h}) AS has_{h}" for h in HAS)}
            FROM _keyed AS m GROUP BY page
        )
        SELECT u.page, u.all_bits, u.no_bits,
               {", ".join(f"coalesce(u.has_{h}, u.no_bits) AS has_{h}" for h in HAS)}, {tags}
        FROM u LEFT JOIN (
            PIVOT _tag_pages ON node_key IN ({", ".join(map(str, nodes))})
            USING any_value(bits) GROUP BY page
        ) AS t ON t.page = u.page
        ORDER BY u.page
    """)
    for temporary in ("_tag_pages", "_tagged", "_keyed"):
        con.execute(f"DROP TABLE {temporary}")
    con.execute(f"""
        CREATE TABLE search_subjects AS
        SELECT m.motion_key, s.subject_id, s.sex, {_number("s.age_years")} AS age_years,
               {_number("s.height_m")} AS height_m, {_number("s.mass_kg")} AS mass_kg
        FROM motion_subjects AS ms
        JOIN search_motions AS m ON m.motion_id = ms.motion_id
        JOIN subjects AS s ON s.subject_id = ms.subject_id
        ORDER BY m.motion_key, s.subject_id
    """)
    con.execute("""
        CREATE TABLE search_objects AS
        SELECT m.motion_key, mo.object_id, o.label
        FROM motion_objects AS mo
        JOIN search_motions AS m ON m.motion_id = mo.motion_id
        LEFT JOIN objects AS o ON o.object_id = mo.object_id
        ORDER BY m.motion_key, mo.object_id
    """)
    con.execute("CREATE TABLE index_info (key VARCHAR, value VARCHAR)")
    con.executemany(
        "INSERT INTO index_info VALUES (?, ?)",
        [
            ["format", FORMAT],
            ["version", str(VERSION)],
            ["facets", str(facets).lower()],
            ["page_bits", str(PAGE_BITS)],
        ],
    )
