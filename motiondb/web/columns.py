"""A motion's per-motion tables as NumPy columns, for the site's charts and player."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq


def categories(values: np.ndarray) -> tuple[list, np.ndarray]:
    """The distinct values of a column in sorted order and each row's index into them
    (hashing: no Python comparison per row; a missing value gets -1)."""
    codes, distinct = pd.factorize(values, sort=True)
    return distinct.tolist(), codes


def read_columns(path: Path) -> dict[str, np.ndarray] | None:
    """A Parquet file's columns as NumPy arrays, or None when the file does not exist."""
    if not path.exists():
        return None
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
