"""Sets of motions as bitmap pages: stored by the search tables, yielded by compiled queries.

Motions are numbered by ``motion_key`` (their rank by id) and cut into pages of
:data:`PAGE_BITS`. A set of motions is a ``UBIGINT`` per page whose bit ``k % PAGE_BITS``
(value ``1 << (k % PAGE_BITS)``) on page ``k // PAGE_BITS`` stands for motion ``k``, so the
set algebra is DuckDB's vectorised integer ``&``, ``|`` and ``~``. The index
(:mod:`motiondb.db.index`) builds its ``search_pages`` with :func:`page_sql`, :func:`bits_sql`
and :func:`bitmap`, the query compiler (:mod:`motiondb.db.query`) aggregates facet matches with
the SQL ones, and the search (:mod:`motiondb.db.search`) turns pages back into keys with
:func:`keys` or into an Arrow filter with :func:`flags`.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

PAGE_BITS = 64
"""Motions per page of the search bitmaps (one ``UBIGINT``)."""


def page_sql(key: str) -> str:
    """SQL of the page of the motion key column ``key``."""
    return f"({key} // {PAGE_BITS})::INTEGER"


def bits_sql(key: str) -> str:
    """SQL aggregate of the bitmap of the motion keys ``key`` in a group of one page."""
    return f"bit_or(1::UBIGINT << ({key} % {PAGE_BITS})::UBIGINT)"


def bitmap(keys: np.ndarray, pages: int) -> np.ndarray:
    """The ``pages`` bitmap pages (uint64) of the motion keys ``keys`` (any order, repeats)."""
    flags = np.zeros(pages * PAGE_BITS, bool)
    flags[keys] = True
    return np.packbits(flags, bitorder="little").view("<u8").astype(np.uint64)


def words(pages: np.ndarray, bits: np.ndarray, motions: int) -> np.ndarray:
    """The bitmap pages ``bits`` numbered ``pages`` (any order) as one little-endian uint64
    array of the pages of motion keys ``0..motions-1``, absent pages empty."""
    dense = np.zeros(-(-motions // PAGE_BITS), "<u8")
    dense[pages] = bits
    return dense


def flags(pages: np.ndarray, bits: np.ndarray, motions: int) -> pa.BooleanArray:
    """The set as Arrow booleans by motion key ``0..motions-1``: the bits of :func:`words`
    (Arrow's validity and boolean buffers hold bit ``k % 8`` of byte ``k // 8`` for item ``k``,
    the bit order of little-endian words), not copied."""
    buffer = pa.py_buffer(words(pages, bits, motions))
    return pa.BooleanArray.from_buffers(pa.bool_(), motions, [None, buffer])


def keys(pages: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """The motion keys (ascending, int32) set in the bitmap pages ``bits`` numbered ``pages``
    (any order)."""
    dense = words(pages, bits, (int(pages.max()) + 1) * PAGE_BITS if len(pages) else 0)
    flags = np.unpackbits(dense.view(np.uint8), bitorder="little").view(bool)
    return np.flatnonzero(flags).astype(np.int32)
