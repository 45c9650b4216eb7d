"""Sets of motions as bitmap pages: stored by the search tables, yielded by compiled queries.

Motions are numbered by ``motion_key`` (their rank by id) and cut into pages of
:data:`PAGE_BITS`. A set of motions is a DuckDB ``BIT`` string per page whose bit
``k % PAGE_BITS`` on page ``k // PAGE_BITS`` stands for motion ``k``. The index
(:mod:`motiondb.db.index`) builds its ``search_pages`` with :func:`page_sql` and
:func:`bits_sql`, the query compiler (:mod:`motiondb.db.query`) aggregates facet matches with
them, and the search (:mod:`motiondb.db.search`) turns pages back into keys with :func:`keys`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

PAGE_BITS = 16384
"""Motions per page of the search bitmaps (2 KiB ``BIT`` strings, stored inline by DuckDB)."""


def page_sql(key: str) -> str:
    """SQL of the page of the motion key column ``key``."""
    return f"({key} // {PAGE_BITS})::INTEGER"


def bits_sql(key: str) -> str:
    """SQL aggregate of the bitmap of the motion keys ``key`` in a group of one page."""
    return f"bitstring_agg(({key} % {PAGE_BITS})::INTEGER, 0, {PAGE_BITS - 1})"


def keys(pages: Sequence[tuple[int, str]]) -> np.ndarray:
    """The motion keys (ascending, int32) set in ``(page, bits)`` rows, pages in order."""
    if not pages:
        return np.zeros(0, np.int32)
    flags = np.frombuffer("".join(bits for _, bits in pages).encode("ascii"), np.uint8)
    row, bit = np.divmod(np.flatnonzero(flags == ord("1")), PAGE_BITS)
    numbers = np.array([page for page, _ in pages], np.int64)
    return (numbers[row] * PAGE_BITS + bit).astype(np.int32)
