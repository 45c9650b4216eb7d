"""The DuckDB index: the published tables, the motion description tree and the search tables.

One file (``results/index/motiondb.duckdb``) built from ``results/tables/*.parquet`` and the
tree. It holds

- every Parquet table under its own name: the per-frame tables (:func:`is_viewed`) as views
  over their Parquet files, all others copied as tables, sorted by their primary key, with the
  table and column descriptions of :mod:`motiondb.db.tables` as comments;
- ``tree_nodes`` (node_key = position in depth-first order, node_id, label, parent_id, path,
  depth, description, synonyms, kit_id, last_key: the node's subtree is the keys
  ``node_key..last_key``) and ``tree_closure(ancestor, descendant, depth)``;
- the search tables the query compiler (:mod:`motiondb.db.query`) compiles to and
  :mod:`motiondb.db.search` runs on: ``search_motions`` (one row per motion: ``motion_key``,
  its rank by id, and the other motion facets, among them ``fit_error_m``, the one definition
  of a motion's fit error, which the site reads too: :func:`fit_errors`),
  ``search_subjects`` and ``search_objects`` (subject and object facets by ``motion_key``; the
  text facets' columns hold their values folded by :func:`motiondb.db.query.fold`),
  ``search_pages`` (a row per page of :data:`~motiondb.db.pages.PAGE_BITS` (64) motion keys,
  in page order, with ``UBIGINT`` bitmaps of a bit per motion, bit ``k % 64`` for motion
  ``k``: ``all_bits`` set for every motion, ``no_bits`` for none, ``has_video``,
  ``has_force``, ``has_imu``, and ``tag_<n>`` for the motions tagged with the tree's node
  ``n`` or a node below it) and ``search_rows`` (the ``motions`` rows by
  ``motion_key`` with the full paths of their own tags as ``tags``);
- macros ``motions_under(term)`` (motion ids tagged at or below the node with this full path or
  id) and ``subtree(term)`` (the node ids of that subtree);
- ``index_info(key, value)``: format, version, whether facets are available;
  ``index_files(table_name, path)``: the Parquet file of each view, relative to the index's
  folder (for a partitioned table the glob of its parts, ``../tables/<name>/*.parquet``).

Views and the working directory. A view stores the path of its Parquet file relative to the
index's folder (``../tables/<name>/*.parquet`` in a results folder), so the results folder can be
moved or copied as a whole. DuckDB resolves a relative path against the working directory first
and then against the folders of its ``file_search_path`` setting, never against the database
file (duckdb#2342). :func:`connect` makes the views independent of the working directory: it
sets ``file_search_path`` (globally: for all connections to the file, ``con.cursor()`` ones
too) to the index's folder; and where a file at the same relative path from the working
directory would be read instead (``../tables/markers.parquet`` of another results folder, as
DuckDB tries the working directory first), it shadows that view on its own connection with a
temporary view over the absolute path (a cursor, another connection, has only the stored
views). The plain DuckDB command line reads the views when started in the index's folder, or
after ``SET file_search_path`` to it.

Builds and readers. An index is built in a temporary file beside it (``.<name>.<pid>.tmp``) and
renamed into place when complete, so readers (any number, read-only) see the previous index or
the new one, never a partial file; a build first removes the temporary files that killed
builds left behind. The file's bytes differ from build to build (DuckDB's storage layout);
:func:`contents` digests what a reader sees, for comparing two builds.

The same tree and search tables can be built in memory from an annotation table alone
(:func:`annotations_database`), so queries run on any tree and annotations without a workflow.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import os
import re
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from duckdb.sqltypes import VARCHAR

from motiondb.db.pages import PAGE_BITS, bitmap, bits_sql, page_sql
from motiondb.db.query import FACETS, fold
from motiondb.db.tables import TABLES
from motiondb.errors import InputError
from motiondb.taxonomy import Node, TaxonomyError, Tree

__all__ = [
    "DEFAULT_INDEX",
    "FORMAT",
    "VERSION",
    "annotations_database",
    "build_index",
    "connect",
    "contents",
    "digest",
    "fit_errors",
    "has_facets",
    "index_tree",
    "is_viewed",
    "load_annotations",
    "remove_leftovers",
]

FORMAT = "motiondb-index"
VERSION = 4
DEFAULT_INDEX = Path("results") / "index" / "motiondb.duckdb"
PER_FRAME_KEYS = frozenset({"frame", "sample"})
"""A table whose primary key has one of these columns is per frame or sample: large."""

BUILD_MEMORY = "4GB"
"""DuckDB's memory limit while building an index (sorts and aggregates spill to disk beyond it)."""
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


def build_index(
    tables: Mapping[str, str | Path],
    tree: Tree,
    out: str | Path,
    check: Callable[[Path], None] = lambda _: None,
) -> None:
    """Build the index file ``out`` from Parquet tables (name -> its file, or its folder of
    parts for a partitioned table: :meth:`motiondb.layout.Layout.table`) and the tree.

    Built in a temporary file beside ``out`` and renamed into place, so ``out`` is either the
    previous index or the complete new one; temporary files of earlier builds that were killed
    are removed first (:func:`remove_leftovers`). ``check`` sees the complete temporary file
    before the rename and stops it by raising (the privacy gate). InputError names a missing
    table, an unreadable Parquet file or a motion tag that is not a node of the tree. DuckDB
    builds with one thread within :data:`BUILD_MEMORY` (10 M motions: about 5 GB resident in
    all, search bitmaps made with NumPy included).
    """
    out = Path(out)
    missing = [name for name in SEARCH_INPUTS if name not in tables]
    if missing:
        raise InputError(out, f"cannot build the index without the tables {missing}")
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_leftovers(out, time.time())
    tmp = out.parent / f".{out.name}.{os.getpid()}.tmp"
    _remove(tmp)
    try:
        con = duckdb.connect(str(tmp))
        try:
            con.execute("SET threads = 1")  # one writer thread: a deterministic file layout
            con.execute(f"SET memory_limit = '{BUILD_MEMORY}'")  # spills beyond it
            con.execute("SET file_search_path = ?", [str(out.parent.resolve())])
            views: dict[str, str] = {}
            for name in sorted(tables):
                relative = _add_table(con, name, Path(tables[name]), out.parent)
                if relative is not None:
                    views[name] = relative
            _add_files(con, views)
            _add_tree(con, tree)
            _check_tags(con, tree, Path(tables["motion_tags"]))
            _add_search(con, facets=True)
            con.execute("CHECKPOINT")
        finally:
            con.close()
        check(tmp)
        os.replace(tmp, out)
    finally:
        _remove(tmp)


def remove_leftovers(out: str | Path, started: float) -> list[Path]:
    """Delete the temporary files (``.<name>.<pid>.tmp``, ``.tmp.wal``) of dead builds of ``out``.

    A file is a dead build's when no process ``pid`` runs, or when one does (the id was reused)
    but no DuckDB holds a lock on the file and it was last written before ``started`` (the
    current build's start, seconds since the epoch). This process's own files are left alone.
    Returns the files removed.
    """
    out = Path(out)
    pattern = re.compile(rf"\.{re.escape(out.name)}\.([0-9]+)\.tmp(\.wal)?")
    removed = []
    for path in sorted(out.parent.iterdir()):
        match = pattern.fullmatch(path.name)
        if match is None or int(match.group(1)) == os.getpid():
            continue
        database = path.with_name(path.name.removesuffix(".wal"))
        try:
            dead = not _running(int(match.group(1))) or (
                not _locked(database) and path.stat().st_mtime < started
            )
        except FileNotFoundError:
            continue  # removed meanwhile, by another build
        if dead:
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def connect(
    path: str | Path = DEFAULT_INDEX, *, read_only: bool = True
) -> duckdb.DuckDBPyConnection:
    """Open an index (read-only by default: any number of processes at once) and check it.

    The views read their Parquet files from any working directory (see the module docstring).
    """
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
    folder = path.parent.resolve()
    con.execute("SET GLOBAL file_search_path = ?", [str(folder)])
    files = con.execute("SELECT table_name, path FROM index_files ORDER BY table_name").fetchall()
    for name, relative in files:
        if not _misleading(folder, relative):
            continue
        parquet = folder / relative
        try:
            con.execute(
                f'CREATE TEMP VIEW "{name}" AS SELECT * FROM read_parquet({_literal(str(parquet))})'
            )
        except duckdb.Error as exc:
            con.close()
            raise InputError(
                parquet, f"cannot read the Parquet file of view {name}: {exc}"
            ) from None
    return con


def contents(db: str | Path | duckdb.DuckDBPyConnection) -> dict[str, str]:
    """A SHA-256 of every table, view and macro of an index, by ``"<kind> <name>"``.

    What a reader sees, in a canonical form: an object's name, comment and definition (a
    view's SQL, a macro's body), its columns (name, type, comment) in order, and its rows as
    DuckDB's text of each row, sorted. Two indexes hold the same data exactly when their
    contents are equal, whatever the bytes of their files (which differ from build to build).
    ``db`` is an index file or an open connection (e.g. :func:`annotations_database`).
    """
    if isinstance(db, str | Path):
        with connect(db) as con:
            return contents(con)
    objects = db.execute("""
        SELECT 'table', table_name, comment, NULL FROM duckdb_tables()
        WHERE database_name = current_database() AND NOT temporary
        UNION ALL
        SELECT 'view', view_name, comment, sql FROM duckdb_views()
        WHERE database_name = current_database() AND NOT internal AND NOT temporary
        UNION ALL
        SELECT 'macro', function_name, comment, macro_definition FROM duckdb_functions()
        WHERE database_name = current_database() AND NOT internal
          AND function_type IN ('macro', 'table_macro')
        ORDER BY 1, 2
    """).fetchall()
    found = {}
    for kind, name, comment, definition in objects:
        hasher = hashlib.sha256(repr((name, comment, definition)).encode())
        if kind != "macro":
            columns = db.execute(
                "SELECT column_name, data_type, comment FROM duckdb_columns() "
                "WHERE database_name = current_database() AND table_name = ? "
                "ORDER BY column_index",
                [name],
            ).fetchall()
            hasher.update(repr(columns).encode())
            rows = db.sql(f'SELECT md5(CAST(t AS VARCHAR)) AS h FROM "{name}" AS t ORDER BY h')
            for batch in rows.to_arrow_reader():
                hasher.update("".join(batch.column(0).to_pylist()).encode())
        found[f"{kind} {name}"] = hasher.hexdigest()
    return found


def digest(db: str | Path | duckdb.DuckDBPyConnection) -> str:
    """One SHA-256 of an index's :func:`contents`."""
    lines = "".join(f"{key}\t{value}\n" for key, value in sorted(contents(db).items()))
    return hashlib.sha256(lines.encode()).hexdigest()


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


def fit_errors(con: duckdb.DuckDBPyConnection) -> dict[str, float | None]:
    """Each motion's fit error (m), the query facet ``error``: the largest mean marker error
    over its subjects on the frames no calibration was fitted on (out of sample:
    ``fit_summary.held_out_mean_error_m``), None when one is unknown or unfitted."""
    return dict(con.execute("SELECT motion_id, fit_error_m FROM search_motions").fetchall())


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


def _misleading(folder: Path, relative: str) -> bool:
    """Whether DuckDB would read another file than ``folder / relative`` for ``relative``: one
    at that path from the working directory, which it tries first."""
    parts = relative.endswith("/*.parquet")  # a partitioned table's glob: its folder
    relative = relative.removesuffix("/*.parquet")
    try:
        near = Path.cwd() / relative
        found = any(near.glob("*.parquet")) if parts and near.is_dir() else near.is_file()
        return found and not near.samefile(folder / relative)
    except OSError:  # no working directory, or the index's own file is missing
        return False


def _running(pid: int) -> bool:
    """Whether a process with this id exists (POSIX)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):
        return False
    except PermissionError:
        return True  # another user's process
    return True


def _locked(database: Path) -> bool:
    """Whether some process holds a lock on a DuckDB file (a writer holds one while open)."""
    import fcntl  # POSIX; imported here so that reading an index needs no more

    try:
        handle = database.open("rb")
    except OSError:
        return False
    with handle:
        try:
            fcntl.lockf(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.lockf(handle, fcntl.LOCK_UN)
    return False


def _literal(text: str) -> str:
    """A SQL string literal of our own text (file paths, descriptions), quotes doubled."""
    return "'" + text.replace("'", "''") + "'"


def _add_table(
    con: duckdb.DuckDBPyConnection, name: str, source: Path, folder: Path
) -> str | None:
    """A view (per-frame tables) or sorted copy of one table, with its descriptions; ``source``
    is its Parquet file or, for a partitioned table, its folder of parts (read as one table
    through the glob ``<folder>/*.parquet``).

    Returns a view's path or glob relative to ``folder`` (what the view reads), None for a
    table.
    """
    files = sorted(source.glob("*.parquet")) if source.is_dir() else [source]
    for parquet in files:
        try:
            pq.read_schema(parquet)
        except (OSError, pa.ArrowInvalid) as exc:
            raise InputError(parquet, f"cannot read the Parquet table: {exc}") from None
    spec = TABLES.get(name)
    relative = os.path.relpath(source.resolve(), folder.resolve())
    if source.is_dir():
        relative = f"{relative}/*.parquet"
    if not files:  # a partitioned table of no motions: an empty table of its schema
        if spec is None:
            raise InputError(source, "no Parquet file in the table's folder")
        con.register("_empty", spec.schema.empty_table())
        con.execute(f'CREATE TABLE "{name}" AS SELECT * FROM _empty')
        con.unregister("_empty")
        kind, relative = "TABLE", None
    elif is_viewed(name):
        con.execute(f'CREATE VIEW "{name}" AS SELECT * FROM read_parquet({_literal(relative)})')
        kind = "VIEW"
    else:
        order = ", ".join(f'"{c}"' for c in spec.primary_key) if spec else "ALL"
        absolute = str(source.resolve()) + ("/*.parquet" if source.is_dir() else "")
        con.execute(f'CREATE TABLE "{name}" AS SELECT * FROM read_parquet({_literal(absolute)}) '
                    f"ORDER BY {order}")
        kind, relative = "TABLE", None
    if spec is None:
        return relative
    con.execute(f'COMMENT ON {kind} "{name}" IS {_literal(spec.description)}')
    if kind == "TABLE":
        for column in spec.columns:
            con.execute(
                f'COMMENT ON COLUMN "{name}"."{column.name}" IS {_literal(column.description)}'
            )
    return relative


def _add_files(con: duckdb.DuckDBPyConnection, views: Mapping[str, str]) -> None:
    """index_files: the Parquet file of each view (name -> path relative to the index)."""
    files = pa.table(
        {
            "table_name": pa.array(list(views), pa.string()),
            "path": pa.array(list(views.values()), pa.string()),
        }
    )
    con.register("_arrow", files)
    con.execute("CREATE TABLE index_files AS SELECT * FROM _arrow ORDER BY table_name")
    con.unregister("_arrow")
    con.execute(
        "COMMENT ON TABLE index_files IS 'The Parquet file each view reads, relative to the "
        "folder of the index file.'"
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


def _fold(values: pa.ChunkedArray) -> pa.Array:
    """:func:`motiondb.db.query.fold` of a column (a DuckDB Arrow function): once per value."""
    coded = pc.dictionary_encode(values.combine_chunks())
    folded = pa.array([fold(v) for v in coded.dictionary.to_pylist()], pa.string())
    return folded.take(coded.indices)


def _tag_bitmaps(con: duckdb.DuckDBPyConnection, pages: int) -> pa.Table:
    """``page`` and ``tag_<n>``: the bitmap pages of the motions in ``_tagged`` at or below
    each node ``n`` (the node keys ``n..last_key``), made with NumPy a node at a time."""
    tagged = con.execute("SELECT node_key, motion_key FROM _tagged").fetchnumpy()
    last = con.execute("SELECT last_key FROM tree_nodes ORDER BY node_key").fetchnumpy()["last_key"]
    narrow = tagged["node_key"].astype(np.min_scalar_type(len(last)))
    order = np.argsort(narrow, kind="stable")  # a radix sort for up to 65,536 nodes
    motions = tagged["motion_key"][order]
    starts = np.searchsorted(narrow[order], np.arange(len(last) + 1))
    own = np.stack([bitmap(motions[a:b], pages) for a, b in itertools.pairwise(starts)])
    columns = {"page": pa.array(np.arange(pages, dtype=np.int32))}
    for node, end in enumerate(last):
        columns[f"tag_{node}"] = pa.array(np.bitwise_or.reduce(own[node : end + 1], axis=0))
    return pa.table(columns)


def _add_search(con: duckdb.DuckDBPyConnection, *, facets: bool) -> None:
    """search_rows, search_motions, search_pages, search_subjects, search_objects, index_info."""
    con.create_function("motiondb_fold", _fold, [VARCHAR], VARCHAR, type="arrow")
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
                   CASE WHEN bool_or(held_out_mean_error_m IS NULL
                                     OR isnan(held_out_mean_error_m)) THEN NULL
                        ELSE max(held_out_mean_error_m) END AS fit_error_m
            FROM fit_summary GROUP BY motion_id
        )
        SELECT mo.motion_key, mo.motion_id, {_number("mo.duration_s")} AS duration_s,
               mo.n_subjects, motiondb_fold(mo.institution_id) AS institution_id,
               motiondb_fold(i.name) AS institution_name,
               motiondb_fold(mo.project_id) AS project_id,
               motiondb_fold(p.name) AS project_name, f.fit_error_m
        FROM _keyed AS mo
        LEFT JOIN institutions AS i ON i.institution_id = mo.institution_id
        LEFT JOIN projects AS p ON p.project_id = mo.project_id
        LEFT JOIN fit AS f ON f.motion_id = mo.motion_id
        ORDER BY mo.motion_key
    """)
    page, bits = page_sql("m.motion_key"), bits_sql("m.motion_key")
    [(count,)] = con.execute("SELECT count(*) FROM _keyed").fetchall()
    con.register("_arrow", _tag_bitmaps(con, -(-count // PAGE_BITS)))
    nodes = range(con.execute("SELECT count(*) FROM tree_nodes").fetchone()[0])
    con.execute(f"""
        CREATE TABLE search_pages AS
        WITH u AS (
            SELECT {page} AS page, {bits} AS all_bits, 0::UBIGINT AS no_bits,
                   {", ".join(f"{bits} FILTER (WHERE m.has_{h}) AS has_{h}" for h in HAS)}
            FROM _keyed AS m GROUP BY page
        )
        SELECT u.page, u.all_bits, u.no_bits,
               {", ".join(f"coalesce(u.has_{h}, u.no_bits) AS has_{h}" for h in HAS)},
               {", ".join(f"t.tag_{n}" for n in nodes)}
        FROM u JOIN _arrow AS t ON t.page = u.page
        ORDER BY u.page
    """)
    con.unregister("_arrow")
    for temporary in ("_tagged", "_keyed"):
        con.execute(f"DROP TABLE {temporary}")
    con.execute(f"""
        CREATE TABLE search_subjects AS
        SELECT m.motion_key, s.subject_id, motiondb_fold(s.sex) AS sex,
               {_number("s.age_years")} AS age_years,
               {_number("s.height_m")} AS height_m, {_number("s.mass_kg")} AS mass_kg
        FROM motion_subjects AS ms
        JOIN search_motions AS m ON m.motion_id = ms.motion_id
        JOIN subjects AS s ON s.subject_id = ms.subject_id
        ORDER BY m.motion_key, s.subject_id
    """)
    con.execute("""
        CREATE TABLE search_objects AS
        SELECT m.motion_key, motiondb_fold(mo.object_id) AS object_id,
               motiondb_fold(o.label) AS label
        FROM motion_objects AS mo
        JOIN search_motions AS m ON m.motion_id = mo.motion_id
        LEFT JOIN objects AS o ON o.object_id = mo.object_id
        ORDER BY m.motion_key, mo.object_id
    """)
    con.remove_function("motiondb_fold")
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
