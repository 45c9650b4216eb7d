"""A batch's parts of the partitioned dataset tables: every per-motion table of the batch's
motions, public rows only, read motion by motion and written in row groups
(:mod:`motiondb.db.parts`; memory: one motion's tables and one row group per table, whatever
the motion count).

A motion whose per-motion tables cannot be read back contributes no rows; the part's record
(``batches/tables/<batch>.json``) names it, and the tables rule makes it that motion's failure.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.db import tables
from motiondb.db.catalog import MOTION_TABLES, KnownRows, known_rows
from motiondb.db.parts import PartReader, PartWriter, merge
from motiondb.errors import InputError
from motiondb.files import write_atomic
from motiondb.jobs.batches import MotionRun, fingerprint
from motiondb.layout import DERIVED_PREFIX, PARTITIONED, PER_MOTION_TABLES, Layout
from motiondb.manifest import read_manifest
from motiondb.stage import public_message

RECORD_FORMAT = 1
KNOWN_FORMAT = 1  # of the local states the tables and part jobs keep for their next run


def public_rows(name: str, table: pa.Table, visibility: str | None) -> pa.Table:
    """The rows of a motion's per-motion table that may be published: frame data only when
    the C3D file is public, videos only when the video is."""
    if name == "videos":
        return table.filter(pc.equal(table["visibility"], "public"))
    return table if visibility == "public" else table.slice(0, 0)


def part_key(runs: Mapping[str, Mapping[str, MotionRun]], motion_id: str) -> str | None:
    """What a motion's rows of the parts are made from: its manifest (visibility) and each of
    its per-motion tables, by SHA-256 as the stages recorded them; None when a stage has no
    record of it."""
    try:
        return fingerprint("table_parts", runs["ingest"][motion_id].outputs["manifest.json"],
                           [[name, runs[stage][motion_id].outputs[f"{name}.parquet"]]
                            for name, stage in PER_MOTION_TABLES.items()])
    except KeyError:
        return None


def _known_parts(layout: Layout, batch: str) -> tuple[dict[str, str], dict[str, PartReader]]:
    """The last part job's keys and parts of the batch; none when any is missing, unreadable
    or of other columns (every motion is read again)."""
    try:
        doc = json.loads(layout.known_parts_state(batch).read_text(encoding="utf-8"))
        if doc.get("format") != KNOWN_FORMAT:
            return {}, {}
        return doc["motions"], {name: PartReader(layout.known_part(name, batch),
                                                 tables.TABLES[name].schema)
                                for name in PARTITIONED}
    except (OSError, ValueError, KeyError, TypeError, pa.ArrowException):
        return {}, {}


def write_parts(layout: Layout, batch: str, motion_ids: Sequence[str], record: Path,
                runs: Mapping[str, Mapping[str, MotionRun]]) -> tuple[list[dict], int]:
    """Write the batch's part of every partitioned table and the part record; the motions
    whose results cannot be read back ({motion_id, error}) and how many motions' rows came
    from the last parts (those whose :func:`part_key` is unchanged, copied a row group at a
    time: :func:`motiondb.db.parts.merge`; all read again when a last part is damaged)."""
    motion_ids = sorted(motion_ids)
    keys = {m: k for m in motion_ids if (k := part_key(runs, m)) is not None}
    known_keys, known = _known_parts(layout, batch)
    while True:
        parts = {name: PartWriter(name, layout.table_part(name, batch)) for name in PARTITIONED}
        unreadable: list[dict] = []
        try:
            reused = merge(motion_ids, lambda m: m in keys and known_keys.get(m) == keys[m],
                           sorted(known_keys), known, parts,
                           partial(_add_motion, layout, parts=parts,
                                   unreadable=unreadable))
        except (OSError, ValueError, pa.ArrowException):
            for part in parts.values():
                part.discard()
            if not known:
                raise
            known = {}  # a damaged last part: every motion is read
            continue
        except BaseException:
            for part in parts.values():
                part.discard()
            raise
        break
    for part in parts.values():
        part.close()
    failed = {u["motion_id"] for u in unreadable}
    _keep_parts(layout, batch, {m: k for m, k in keys.items() if m not in failed})
    write_atomic(record, json.dumps({"format": RECORD_FORMAT, "batch": batch,
                                     "motions": motion_ids,
                                     "unreadable": unreadable}, indent=1) + "\n")
    return unreadable, reused


def _add_motion(layout: Layout, motion_id: str, parts: Mapping[str, PartWriter],
                unreadable: list[dict]) -> None:
    """Add a motion's public rows of every partitioned table, read from its results (or note
    it in ``unreadable``)."""
    try:
        visibility = read_manifest(layout.manifest(motion_id)).data_visibility
        rows = {name: public_rows(name, pq.read_table(layout.motion_table(motion_id, name)),
                                  visibility)
                for name in PARTITIONED}
    except (OSError, ValueError, KeyError, TypeError, pa.ArrowException, InputError) as exc:
        error = public_message(f"results cannot be read back: {exc}",
                               ((layout.root, DERIVED_PREFIX),))
        unreadable.append({"motion_id": motion_id, "error": error})
        return
    for name, table in rows.items():
        parts[name].add(table)


def _keep_parts(layout: Layout, batch: str, keys: Mapping[str, str]) -> None:
    """Keep the batch's parts (links) and its motions' keys for the next part job."""
    _keep(layout.known_parts_state(batch), keys,
          {layout.table_part(n, batch): layout.known_part(n, batch) for n in PARTITIONED})


def _keep(state: Path, keys: Mapping[str, str], links: Mapping[Path, Path]) -> None:
    """Write a job's local state for its next run: hard links to what it wrote (``links``:
    output -> link) and each motion's key; the old keys go first, so a key never vouches
    for rows of another build."""
    state.unlink(missing_ok=True)
    for source, target in links.items():
        _link(source, target)
    write_atomic(state, json.dumps({"format": KNOWN_FORMAT, "motions": dict(sorted(keys.items()))},
                                   separators=(",", ":")) + "\n")


def _link(source: Path, target: Path) -> None:
    """Replace ``target`` by a hard link to ``source`` (a copy where links fail)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
    os.close(fd)
    os.unlink(tmp)
    try:
        os.link(source, tmp)
    except OSError:
        shutil.copyfile(source, tmp)
    os.replace(tmp, target)


def read_unreadable(records: Sequence[Path]) -> dict[str, str]:
    """Motion id -> error of the motions whose results the part jobs could not read back."""
    found = {}
    for path in records:
        for entry in json.loads(Path(path).read_text(encoding="utf-8"))["unreadable"]:
            found[entry["motion_id"]] = entry["error"]
    return found


def remove_stale_parts(layout: Layout, batches: Sequence[str]) -> list[Path]:
    """Delete the parts of batches that are no longer planned (their motions were removed),
    so that a table's folder holds exactly its parts; the files removed."""
    removed = []
    for name in PARTITIONED:
        for path in layout.table_files(name):
            if path.stem not in batches:
                path.unlink()
                removed.append(path)
    return removed




def read_known_rows(layout: Layout) -> KnownRows:
    """What the last tables job made (motiondb.db.catalog.KnownRows): its keys and its tables
    of motion rows; nothing when the keys are missing or unreadable (every motion is read;
    tables that cannot be read are :meth:`KnownRows.readers`' concern)."""
    try:
        doc = json.loads(layout.tables_state.read_text(encoding="utf-8"))
        if doc.get("format") != KNOWN_FORMAT:
            return KnownRows()
        return known_rows(doc["motions"], {n: layout.known_table(n) for n in MOTION_TABLES})
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return KnownRows()


def write_known(layout: Layout, keys: dict[str, str]) -> None:
    """Keep each motion's key and the MOTION_TABLES just written for the next tables job
    (local, never published; hard links, a copy where links fail)."""
    _keep(layout.tables_state, keys,
          {layout.table(n): layout.known_table(n) for n in MOTION_TABLES})
