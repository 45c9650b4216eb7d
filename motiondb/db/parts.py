"""Dataset table files written and read a row group at a time, motion after motion: the
memory of a job that writes or reuses a table's rows is a row group, whatever the number of
motions."""

from __future__ import annotations

import bisect
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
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
        """Add rows (cast to the table's schema)."""
        if table.num_rows:
            same = table.schema.equals(self.schema, check_metadata=False)
            self.pending.append(table if same else table.cast(self.schema))
            self.rows += table.num_rows
        if self.rows >= GROUP_ROWS:
            self._flush(GROUP_ROWS)

    def _flush(self, rows: int) -> None:
        """Write the held rows as groups of ``rows`` rows; keep the rest of a group held."""
        held = pa.concat_tables(self.pending)
        whole = held.num_rows - held.num_rows % rows
        if whole:  # one chunk per column: the bytes do not depend on how rows were added
            self.writer.write_table(held.slice(0, whole).combine_chunks(), row_group_size=rows)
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
        self.ids: list[str] = []  # the held row group's motion ids
        self.start = 0  # its first row not passed over

    def between(self, first: str, last: str) -> Iterator[pa.Table]:
        """The rows of the motions ``first`` to ``last`` (ids), a row group's at a time;
        rows before are passed over, so ask in id order. Found by bisection, not a scan."""
        while True:
            low = bisect.bisect_left(self.ids, first, self.start)
            high = bisect.bisect_right(self.ids, last, low)
            if high > low:
                yield self.held.slice(low, high - low)
            self.start = high
            if high < len(self.ids) or self.group == self.file.num_row_groups:
                return  # a later motion is held, or the file is read
            self.held = self.file.read_row_group(self.group)
            self.ids = self.held["motion_id"].to_pylist()
            self.start, self.group = 0, self.group + 1

    def rows(self, motion_id: str) -> pa.Table:
        """The rows of one motion (as :meth:`between`)."""
        return pa.concat_tables([self.held.slice(0, 0), *self.between(motion_id, motion_id)])


def merge(motion_ids: Sequence[str], reusable: Callable[[str], bool], known: Sequence[str],
          readers: Mapping[str, PartReader], writers: Mapping[str, PartWriter],
          make: Callable[[str], None], before_copy: Callable[[], None] = lambda: None) -> int:
    """Write the rows of ``motion_ids`` (sorted) in order: a motion's known rows copied from
    ``readers`` to ``writers`` when ``reusable(motion)`` (``known``: the sorted ids the readers
    hold), else ``make(motion)``, which adds its rows to the writers; ``before_copy()`` runs
    before each copy (to add rows ``make`` holds). A run of consecutive reusable motions is
    copied at once, a row group at a time. Returns the number of motions copied; a damaged
    known file raises (OSError, ValueError or ArrowException) after rows were added, so the
    caller starts again without readers."""
    run: list[str] = []

    def copy() -> None:
        before_copy()
        whole = (bisect.bisect_right(known, run[-1]) - bisect.bisect_left(known, run[0])
                 == len(run))  # no motion of the known rows is missing from the run
        for first, last in [(run[0], run[-1])] if whole else [(m, m) for m in run]:
            for name, reader in readers.items():
                for rows in reader.between(first, last):
                    writers[name].add(rows)

    copied = 0
    for motion_id in motion_ids:
        if readers and reusable(motion_id):
            run.append(motion_id)
            continue
        if run:
            copy()
            copied, run = copied + len(run), []
        make(motion_id)
    if run:
        copy()
        copied += len(run)
    return copied
