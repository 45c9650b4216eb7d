"""Searching the index: compiled queries (:mod:`motiondb.db.query`) run on a DuckDB connection.

The connection is an index (:func:`motiondb.db.index.connect`) or the in-memory database of
:func:`motiondb.db.index.annotations_database`. :func:`matching_keys` runs a compiled query and
expands its bitmap pages into motion keys; :func:`matching_ids` (an Arrow array) and
:func:`motion_ids` (a list) take their ids from the array of every id by key, read once per
read-only connection, and :func:`search` fetches the matching rows. Every failure, in the
query or in evaluating it, is a :class:`~motiondb.db.query.QueryError`.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import duckdb
import numpy as np
import pyarrow as pa

from motiondb.db import index, pages
from motiondb.db.query import CompiledQuery, QueryError, compile_query
from motiondb.taxonomy import Tree

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["matching_ids", "matching_keys", "motion_ids", "search"]

_HITS = "_motiondb_hits"
"""Name under which the matching motion keys are registered on the connection."""
_IDS: weakref.WeakKeyDictionary[duckdb.DuckDBPyConnection, pa.Array] = weakref.WeakKeyDictionary()
"""The ids of :func:`_all_ids`, by read-only connection."""


@contextmanager
def _evaluating(query: str) -> Iterator[None]:
    """A DuckDB error in the block as a QueryError marking the whole query (not a traceback)."""
    try:
        yield
    except duckdb.InterruptException:
        raise
    except duckdb.Error as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise QueryError(
            query, 0, f"the index could not evaluate the query: {first}", length=len(query)
        ) from exc


def matching_keys(con: duckdb.DuckDBPyConnection, compiled: CompiledQuery) -> np.ndarray:
    """The ``motion_key`` values (ascending, int32) of the motions a compiled query matches."""
    found = _pages(con, compiled)
    return pages.keys(found["page"], found["bits"])


def _pages(con: duckdb.DuckDBPyConnection, compiled: CompiledQuery) -> dict[str, np.ndarray]:
    """The ``page`` and ``bits`` columns of a compiled query's result (in no order)."""
    with _evaluating(compiled.query):
        return con.execute(compiled.sql, compiled.params).fetchnumpy()


def _all_ids(con: duckdb.DuckDBPyConnection) -> pa.Array:
    """Every ``motion_id`` of ``search_motions`` at the position of its ``motion_key`` (the
    keys are ``0..n-1``, as the index numbers them).

    Kept for the life of a read-only connection (an index, which cannot change while open), so
    only its first query reads them.
    """
    ids = _IDS.get(con)
    if ids is None:
        table = con.sql("SELECT motion_key, motion_id FROM search_motions").to_arrow_table()
        keys, ids = table.column(0).to_numpy(), table.column(1).combine_chunks()
        if np.any(keys != np.arange(len(keys))):  # an index stores them in key order
            ids = ids.take(np.argsort(keys))
        [(mode,)] = con.execute("SELECT current_setting('access_mode')").fetchall()
        if mode == "read_only":
            _IDS[con] = ids
    return ids


@contextmanager
def _registered(con: duckdb.DuckDBPyConnection, keys: np.ndarray) -> Iterator[None]:
    """The keys as the table ``_motiondb_hits(motion_key)`` on ``con`` while in the block."""
    con.register(_HITS, pa.table({"motion_key": pa.array(keys, pa.int32())}))
    try:
        yield
    finally:
        con.unregister(_HITS)


def matching_ids(
    con: duckdb.DuckDBPyConnection, query: str, tree: Tree, *, facets: bool = True
) -> pa.StringArray:
    """Ids of the motions matching ``query`` (sorted) as an Arrow array, on an open connection."""
    found = _pages(con, compile_query(query, tree, facets=facets))
    with _evaluating(query):
        ids = _all_ids(con)
    return ids.filter(pages.flags(found["page"], found["bits"], len(ids)))


def motion_ids(
    con: duckdb.DuckDBPyConnection, query: str, tree: Tree, *, facets: bool = True
) -> list[str]:
    """Ids of the motions matching ``query`` (sorted), on an open connection."""
    return matching_ids(con, query, tree, facets=facets).to_pylist()


def search(
    db: str | Path | duckdb.DuckDBPyConnection, query: str, *, tree: Tree | None = None
) -> pd.DataFrame:
    """Rows of the ``motions`` table matching ``query``, sorted by id, with a ``tags`` column.

    ``db`` is an index file (opened read-only) or an open connection (see the module
    docstring). ``tags`` lists the full paths of each motion's own tags. The tree defaults to
    the one stored in the index.
    """
    if isinstance(db, str | Path):
        with index.connect(db) as con:
            return search(con, query, tree=tree)
    with _evaluating(query):
        tree = tree if tree is not None else index.index_tree(db)
        facets = index.has_facets(db)
    keys = matching_keys(db, compile_query(query, tree, facets=facets))
    with _evaluating(query), _registered(db, keys):
        return db.sql(
            f"SELECT r.* EXCLUDE (motion_key) FROM search_rows AS r SEMI JOIN {_HITS} AS h "
            "ON h.motion_key = r.motion_key ORDER BY r.motion_key"
        ).df()
