"""What the website shows, read from the published tables: motions, subjects, objects, tags.

Each motion's fit error is the index's (:func:`motiondb.db.index.fit_errors`), passed in.

Only published tables are read (``results/tables/*.parquet``), so private subject fields never
reach the site; files are filtered to ``visibility == public``. Everything is sorted so that the
same tables give the same pages byte for byte.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.db.tables import TABLES
from motiondb.errors import InputError
from motiondb.layout import DERIVED_PREFIX, MOTION_STAGES, PARTITIONED, Layout
from motiondb.taxonomy import Tree

REQUIRED_TABLES = (
    "dataset", "motions", "motion_subjects", "motion_objects", "motion_tags", "subjects", "objects",
    "files", "fit_summary", "fit_quality", "institutions", "projects",
)


@dataclass(frozen=True)
class Catalog:
    """The tables the site reads, by table name, as Arrow tables (NaN floats as nulls)."""

    arrays: Mapping[str, pa.Table]

    def arrow(self, name: str) -> pa.Table | None:
        """A table (None when it is absent)."""
        return self.arrays.get(name)

    def table(self, name: str) -> list[dict]:
        """Rows of a table as dicts (empty when the table is absent): for the small tables."""
        table = self.arrays.get(name)
        return [] if table is None else table.to_pylist()


def _nulls(table: pa.Table) -> pa.Table:
    """``table`` with NaN floats as nulls (JSON and templates treat them as missing)."""
    for i, column in enumerate(table.schema):
        if pa.types.is_floating(column.type):
            values = table.column(i)
            table = table.set_column(i, column, pc.if_else(
                pc.is_nan(values), pa.scalar(None, column.type), values))
    return table


def read_arrow(paths: Iterable[Path]) -> pa.Table | None:
    """A Parquet table (its file, or the parts of a partitioned table) with NaN floats as
    nulls (None for no file); InputError naming the file when unreadable."""
    parts = []
    for path in paths:
        try:
            parts.append(_nulls(pq.read_table(path)))
        except (OSError, ValueError) as exc:
            raise InputError(path, f"cannot read Parquet table: {exc}") from None
    return pa.concat_tables(parts, promote_options="permissive") if parts else None


def read_table(paths: Iterable[Path]) -> list[dict]:
    """A Parquet table (its file, or the parts of a partitioned table) as a list of row dicts,
    NaN floats as None; InputError naming the file when unreadable."""
    table = read_arrow(paths)
    return [] if table is None else table.to_pylist()


def load_catalog(tables_dir: Path, optional: Iterable[str] = ()) -> Catalog:
    """Read the required tables (and the optional ones that exist) from ``tables_dir`` (the
    results folder's ``tables/``)."""
    layout = Layout(Path(tables_dir).parent)
    arrays = {}
    for name in REQUIRED_TABLES:
        files = layout.table_files(name)
        if not all(path.exists() for path in files) or (not files and name not in PARTITIONED):
            raise InputError(layout.table(name),
                             "table missing: run the workflow's tables rule first")
        table = read_arrow(files)
        arrays[name] = TABLES[name].schema.empty_table() if table is None else table
    for name in optional:
        table = read_arrow(path for path in layout.table_files(name) if path.exists())
        if table is not None:
            arrays[name] = table
    return Catalog(arrays)


def dataset_info(catalog: Catalog) -> dict:
    """What the pages say of the dataset (the ``dataset`` table's row): name, version,
    license, citation (text, DOI), description, homepage."""
    (row,) = catalog.table("dataset")
    return {**row, "citation": {"text": row["citation"], "doi": row["doi"]}}


def public_files(catalog: Catalog) -> tuple[pa.Table, pa.Table | None]:
    """The files a motion page offers: public raw and derived files, except recorded videos,
    which are only published as their anonymised web versions (the rows of the ``videos``
    table that have one; a video without one is not published at all)."""
    files = catalog.arrow("files")
    files = files.filter(pc.and_(pc.equal(files["visibility"], "public"),
                                 pc.not_equal(files["kind"], "video")))
    videos = catalog.arrow("videos")
    if videos is not None:
        videos = videos.filter(pc.and_kleene(
            pc.and_kleene(pc.equal(videos["visibility"], "public"),
                          pc.equal(videos["status"], "ok")),
            pc.invert(pc.or_kleene(pc.is_null(videos["path"]), pc.equal(videos["path"], "")))))
    return files, videos


def _video_file(video: Mapping) -> dict:
    """A published video as a motion's file."""
    return {
        "motion_id": video["motion_id"], "path": f"{DERIVED_PREFIX}/{video['path']}",
        "kind": "video", "bytes": video["bytes"], "sha256": video["sha256"],
        "visibility": "public", "originated_from": video["source"],
        "sync_offset_s": video["sync_offset_s"], "camera": video["camera"],
        "poster": video["poster"],
    }


class _Rows:
    """A table's rows grouped by motion: the rows of motion ``i`` of ``ids`` (sorted) are
    rows ``starts[i]:stops[i]`` of the table sorted by motion id."""

    def __init__(self, table: pa.Table | None, ids: np.ndarray) -> None:
        if table is None or not table.num_rows:
            self.table, self.starts = None, None
            return
        keys = np.asarray(table.column("motion_id").to_pylist(), dtype=str)
        if len(keys) > 1 and (keys[1:] < keys[:-1]).any():  # the tables job sorts its rows
            order = np.argsort(keys, kind="stable")
            table, keys = table.take(pa.array(order)), keys[order]
        self.table = table
        self.starts = np.searchsorted(keys, ids, side="left")
        self.stops = np.searchsorted(keys, ids, side="right")

    def of(self, positions: Sequence[int]) -> list[list[dict]]:
        """The rows of the motions at ``positions``, one list per motion: one conversion for
        all of them (a slice when they are consecutive, else a take)."""
        if self.table is None or not len(positions):
            return [[] for _ in positions]
        starts, stops = self.starts[positions], self.stops[positions]
        counts = stops - starts
        if (starts[1:] == stops[:-1]).all():  # consecutive motions: one slice
            rows = self.table.slice(int(starts[0]), int(stops[-1] - starts[0])).to_pylist()
        else:
            rows = self.table.take(pa.array(np.concatenate(
                [np.arange(a, b) for a, b in zip(starts, stops, strict=True)]),
                pa.int64())).to_pylist()
        ends = np.cumsum(counts)
        return [rows[end - count:end] for end, count in zip(ends.tolist(), counts.tolist(),
                                                          strict=True)]


class MotionRecords:
    """One record per motion (sorted by id) with its subjects, objects, tags, fit, stages,
    files and ``fit_error_m`` (the index's, the query facet ``error``:
    :func:`motiondb.db.index.fit_errors`), made from the catalog's Arrow tables when asked
    for, so that the records of all motions are never held at once."""

    CHUNK = 500  # motions made at once when iterating

    def __init__(self, catalog: Catalog, tree: Tree,
                 fit_errors: Mapping[str, float | None]) -> None:
        self._order = {node.id: n for n, node in enumerate(tree.nodes)}
        motions = catalog.arrow("motions")
        self._motions = motions.take(pc.sort_indices(motions, [("motion_id", "ascending")]))
        self.ids: list[str] = self._motions.column("motion_id").to_pylist()
        self._position = {m: i for i, m in enumerate(self.ids)}
        keys = np.asarray(self.ids, dtype=str)
        files, videos = public_files(catalog)
        self._rows = {name: _Rows(table, keys) for name, table in (
            ("subjects", catalog.arrow("motion_subjects")),
            ("objects", catalog.arrow("motion_objects")),
            ("tags", catalog.arrow("motion_tags")),
            ("fit", catalog.arrow("fit_summary")),
            ("stages", catalog.arrow("motion_stages")),
            ("files", files), ("videos", videos))}
        self._errors = fit_errors
        tags = self._rows["tags"]
        self.tags: dict[str, tuple[str, ...]] = {
            motion_id: self._tags(rows)
            for motion_id, rows in zip(self.ids, tags.of(range(len(self.ids))), strict=True)}

    def _tags(self, rows: Sequence[Mapping]) -> tuple[str, ...]:
        order = self._order
        return tuple(sorted({t["node_id"] for t in rows if t["node_id"] in order},
                            key=order.__getitem__))

    def __len__(self) -> int:
        return len(self.ids)

    def __iter__(self) -> Iterator[dict]:
        for start in range(0, len(self.ids), self.CHUNK):
            yield from self._make(range(start, min(start + self.CHUNK, len(self.ids))))

    def records(self, motion_ids: Iterable[str]) -> list[dict]:
        """The records of motions by id, in the order given."""
        positions = [self._position[m] for m in motion_ids]
        distinct = sorted(set(positions))
        made = dict(zip(distinct, self._make(distinct), strict=True))
        return [made[p] for p in positions]

    def record(self, motion_id: str) -> dict:
        """The record of a motion."""
        (record,) = self.records([motion_id])
        return record

    def _make(self, positions: Sequence[int]) -> list[dict]:
        groups = {name: rows.of(positions) for name, rows in self._rows.items()}
        motions = self._motions.take(pa.array(positions, pa.int64())).to_pylist()
        out = []
        for n, motion in enumerate(motions):
            motion_id = motion["motion_id"]
            files = [*groups["files"][n], *map(_video_file, groups["videos"][n])]
            out.append({
                **motion,
                "subjects": sorted(s["subject_id"] for s in groups["subjects"][n]),
                "objects": sorted(o["object_id"] for o in groups["objects"][n]),
                "tags": list(self.tags[motion_id]),
                "fit": sorted(groups["fit"][n], key=lambda f: f["subject_id"]),
                "stages": sorted(groups["stages"][n],
                                 key=lambda s: MOTION_STAGES.index(s["stage"])),
                "fit_error_m": self._errors[motion_id],
                "files": sorted(files, key=lambda f: f["path"]),
            })
        return out


def motion_records(
    catalog: Catalog, tree: Tree, fit_errors: Mapping[str, float | None]
) -> MotionRecords:
    """The motions' records (:class:`MotionRecords`)."""
    return MotionRecords(catalog, tree, fit_errors)


def tag_counts(records: MotionRecords, tree: Tree) -> dict[str, int]:
    """Motions per tree node, counting a motion under a node when it has the node or any
    descendant (every node of the tree, zero included)."""
    counts = dict.fromkeys((n.id for n in tree.nodes), 0)
    for node_ids in records.tags.values():
        for hit in {a for t in node_ids for a in (t, *tree.ancestors(t))}:
            counts[hit] += 1
    return counts


def describe(values: Sequence[float | None]) -> dict[str, float | int | None]:
    """Count, mean, sample standard deviation, min and max of the known values."""
    known = [float(v) for v in values if v is not None]
    if not known:
        return {"n": 0, "mean": None, "sd": None, "min": None, "max": None}
    return {
        "n": len(known),
        "mean": statistics.fmean(known),
        "sd": statistics.stdev(known) if len(known) > 1 else 0.0,
        "min": min(known),
        "max": max(known),
    }


def search_entry(record: Mapping, position: Mapping[str, int]) -> dict:
    """A motion's entry in the search index (:func:`search_index`); ``position``: each tree
    node's index in the tree's node order."""
    return {
        "id": record["motion_id"],
        "c": record["comment"] or "",
        "dt": record["date"] or "",
        "d": record["duration_s"],
        "s": record["subjects"],
        "o": record["objects"],
        "t": [position[t] for t in record["tags"]],
        "v": int(bool(record["has_video"])),
        "f": int(bool(record["has_force"])),
        "m": int(bool(record["has_imu"])),
        "n": record["n_subjects"],
        "i": record["institution_id"],
        "p": record["project_id"],
        "e": record["fit_error_m"],
        "st": record["status"],
    }


def search_index(entries: Sequence[Mapping], tree: Tree, catalog: Catalog) -> dict:
    """The compact index the in-browser list and query evaluator read.

    ``nodes``: ``[id, label, parent index or -1, synonyms]`` in tree order; ``motions``: the
    motions' entries (:func:`search_entry`): id, comment, date, duration ``d`` (s), subject
    and object ids, tag node indices, flags (video, force, IMU), number of subjects,
    institution and project ids, fit error ``e`` (m; the record's ``fit_error_m``, as the
    query facet ``error``) and status; ``subjects``: id -> [sex, age (years), height (m),
    mass (kg)]; ``objects``: id -> label; ``institutions`` and ``projects``: id -> name.
    """
    position = {node.id: n for n, node in enumerate(tree.nodes)}
    nodes = [
        [n.id, n.label, -1 if n.parent is None else position[n.parent], list(n.synonyms)]
        for n in tree.nodes
    ]
    return {
        "nodes": nodes,
        "motions": list(entries),
        "subjects": {
            s["subject_id"]: [s["sex"], s["age_years"], s["height_m"], s["mass_kg"]]
            for s in catalog.table("subjects")
        },
        "objects": {o["object_id"]: o["label"] for o in catalog.table("objects")},
        "institutions": {i["institution_id"]: i["name"] for i in catalog.table("institutions")},
        "projects": {p["project_id"]: p["name"] for p in catalog.table("projects")},
    }
