"""Dataset table files written and read a row group at a time, motion after motion: the
memory of a job that writes or reuses a table's rows is a row group, whatever the number of
motions."""

from __future__ import annotations

import bisect
import os
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from motiondb.db import tables

GROUP_ROWS = 131_072  # rows per row group of a part: readers pay per group, writers hold one


class PartWriter:
    """A table's file, written row group by row group (GROUP_ROWS rows, the last fewer) into
    a temporary file beside it and put in place by :meth:`close`; rows are held until a
    group is full."""

    def __init__(self, name: str, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        os.close(fd)
        self.name, self.path, self.tmp = name, path, Path(tmp)
        self.schema = tables.TABLES[name].schema
        self.writer = pq.ParquetWriter(tmp, self.schema, compression="zstd",
                                       write_statistics=True)
        self.pending: list[pa.Table] = []
        self.rows = 0

    def add(self, table: pa.Table) -> None:
        if table.num_rows:
            self.pending.append(table.cast(self.schema))
            self.rows += table.num_rows
        if self.rows >= GROUP_ROWS:
            self._flush(GROUP_ROWS)

    def _flush(self, rows: int) -> None:
        """Write the held rows as groups of ``rows`` rows; keep the rest of a group held."""
        held = pa.concat_tables(self.pending)
        whole = held.num_rows - held.num_rows % rows
        if whole:
            self.writer.write_table(held.slice(0, whole), row_group_size=rows)
        self.pending = [held.slice(whole)] if whole < held.num_rows else []
        self.rows = held.num_rows - whole

    def close(self) -> None:
        if self.rows:
            self._flush(self.rows)
        self.writer.close()  # an empty part still has the schema
        os.chmod(self.tmp, 0o644)
        os.replace(self.tmp, self.path)

    def discard(self) -> None:
        self.writer.close()
        self.tmp.unlink(missing_ok=True)


class PartReader:
    """A table file whose rows are in motion order (e.g. the last build's, from a job's own
    link: Snakemake removes a job's outputs before it runs), read a row group at a time."""

    def __init__(self, path: Path, schema: pa.Schema) -> None:
        self.file = pq.ParquetFile(path)
        if not self.file.schema_arrow.equals(schema, check_metadata=False):
            raise ValueError(f"{path}: made with other columns")
        self.group, self.held = 0, self.file.schema_arrow.empty_table()
        self.ids: list[str] = []  # the held rows' motion ids
        self.start = 0  # the first held row not passed over

    def rows(self, motion_id: str) -> pa.Table:
        """The motion's rows (motions before it are passed over, so ask in id order; at most
        two row groups are held; a motion's rows are found by bisection, not by a scan)."""
        while self.group < self.file.num_row_groups and (
                self.start == len(self.ids) or self.ids[-1] <= motion_id):
            rest = self.held.slice(self.start)
            group = self.file.read_row_group(self.group)
            self.held = pa.concat_tables([rest, group])
            self.ids = [*self.ids[self.start:], *group["motion_id"].to_pylist()]
            self.start, self.group = 0, self.group + 1
        low = bisect.bisect_left(self.ids, motion_id, self.start)
        high = bisect.bisect_right(self.ids, motion_id, low)
        self.start = high
        return self.held.slice(low, high - low)
