"""A batch's parts of the partitioned tables: the motions' rows in order, in row groups of
GROUP_ROWS rows (readers pay per group: one per motion made a 10,000-motion site read its fit
summaries in 3.7 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from motiondb.db import tables
from motiondb.jobs import tables as parts


def _com_rows(motion: str, frames: int) -> pa.Table:
    """A motion's rows of the com table (numbers by frame)."""
    values: dict[str, object] = {}
    for field in tables.TABLES["com"].schema:
        if field.name in ("motion_id", "subject_id"):
            values[field.name] = [motion if field.name == "motion_id" else "s01"] * frames
        elif pa.types.is_integer(field.type):
            values[field.name] = list(range(frames))
        elif pa.types.is_floating(field.type):
            values[field.name] = np.arange(frames, dtype=float) / 100
        else:
            values[field.name] = [None] * frames
    return tables.to_arrow("com", values)


@pytest.mark.parametrize("group", [7, 1000])
def test_parts_hold_the_rows_in_groups_of_bounded_size(tmp_path: Path, group: int,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(parts, "GROUP_ROWS", group)
    motions = [_com_rows(f"m{k:02d}", frames) for k, frames in enumerate((3, 5, 0, 11, 2))]
    part = parts._Part("com", tmp_path / "com" / "b0.parquet")
    for rows in motions:
        part.add(rows)
    part.close()
    written = pq.ParquetFile(tmp_path / "com" / "b0.parquet")
    sizes = [written.metadata.row_group(g).num_rows for g in range(written.num_row_groups)]
    total = sum(m.num_rows for m in motions)
    assert sizes == [group] * (total // group) + ([total % group] if total % group else [])
    assert written.read().equals(pa.concat_tables(motions))
    assert not list((tmp_path / "com").glob(".*"))  # no temporary file left
