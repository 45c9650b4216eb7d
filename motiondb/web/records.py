"""What the website shows, read from the published tables: motions, subjects, objects, tags.

Each motion's fit error is the index's (:func:`motiondb.db.index.fit_errors`), passed in.

Only published tables are read (``results/tables/*.parquet``), so private subject fields never
reach the site; files are filtered to ``visibility == public``. Everything is sorted so that the
same tables give the same pages byte for byte.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.errors import InputError
from motiondb.layout import DERIVED_PREFIX, MOTION_STAGES, PARTITIONED, Layout
from motiondb.taxonomy import Tree

REQUIRED_TABLES = (
    "dataset", "motions", "motion_subjects", "motion_objects", "motion_tags", "subjects", "objects",
    "files", "fit_summary", "fit_quality", "institutions", "projects",
)


@dataclass(frozen=True)
class Catalog:
    """Rows of the tables the site reads, by table name (lists of dicts, sorted)."""

    rows: Mapping[str, list[dict]]

    def table(self, name: str) -> list[dict]:
        """Rows of a table (empty when the table is absent)."""
        return self.rows.get(name, [])


def read_table(paths: Iterable[Path]) -> list[dict]:
    """A Parquet table (its file, or the parts of a partitioned table) as a list of row dicts,
    NaN floats as None (JSON and templates treat them as missing); InputError naming the file
    when unreadable."""
    rows = []
    for path in paths:
        try:
            table = pq.read_table(path)
        except (OSError, ValueError) as exc:
            raise InputError(path, f"cannot read Parquet table: {exc}") from None
        for i, column in enumerate(table.schema):
            if pa.types.is_floating(column.type):
                values = table.column(i)
                table = table.set_column(i, column, pc.if_else(
                    pc.is_nan(values), pa.scalar(None, column.type), values))
        rows += table.to_pylist()
    return rows


def load_catalog(tables_dir: Path, optional: Iterable[str] = ()) -> Catalog:
    """Read the required tables (and the optional ones that exist) from ``tables_dir`` (the
    results folder's ``tables/``)."""
    layout = Layout(Path(tables_dir).parent)
    rows = {}
    for name in REQUIRED_TABLES:
        files = layout.table_files(name)
        if not all(path.exists() for path in files) or (not files and name not in PARTITIONED):
            raise InputError(layout.table(name),
                             "table missing: run the workflow's tables rule first")
        rows[name] = read_table(files)
    for name in optional:
        files = [path for path in layout.table_files(name) if path.exists()]
        if files:
            rows[name] = read_table(files)
    return Catalog(rows)


def dataset_info(catalog: Catalog) -> dict:
    """What the pages say of the dataset (the ``dataset`` table's row): name, version,
    license, citation (text, DOI), description, homepage."""
    (row,) = catalog.table("dataset")
    return {**row, "citation": {"text": row["citation"], "doi": row["doi"]}}


def _group(rows: Iterable[Mapping], key: str) -> dict[str, list[Mapping]]:
    out: dict[str, list[Mapping]] = {}
    for row in rows:
        out.setdefault(row[key], []).append(row)
    return out


def public_files(catalog: Catalog) -> list[dict]:
    """The files a motion page offers: public raw and derived files, except recorded videos,
    which are only published as their anonymised web versions (the ``videos`` table; a video
    without one is not published at all)."""
    files = [f for f in catalog.table("files")
             if f["visibility"] == "public" and f["kind"] != "video"]
    for video in catalog.table("videos"):
        if video["visibility"] == "public" and video["status"] == "ok" and video["path"]:
            files.append({
                "motion_id": video["motion_id"], "path": f"{DERIVED_PREFIX}/{video['path']}",
                "kind": "video", "bytes": video["bytes"], "sha256": video["sha256"],
                "visibility": "public", "originated_from": video["source"],
                "sync_offset_s": video["sync_offset_s"], "camera": video["camera"],
                "poster": video["poster"],
            })
    return files


def motion_records(
    catalog: Catalog, tree: Tree, fit_errors: Mapping[str, float | None]
) -> list[dict]:
    """One record per motion (sorted by id) with its subjects, objects, tags, fit, files and
    ``fit_error_m``, from ``fit_errors`` by motion id (the index's, the query facet ``error``:
    :func:`motiondb.db.index.fit_errors`)."""
    order = {node.id: n for n, node in enumerate(tree.nodes)}
    subjects = _group(catalog.table("motion_subjects"), "motion_id")
    objects = _group(catalog.table("motion_objects"), "motion_id")
    tags = _group(catalog.table("motion_tags"), "motion_id")
    fits = _group(catalog.table("fit_summary"), "motion_id")
    stages = _group(catalog.table("motion_stages"), "motion_id")
    files = _group(public_files(catalog), "motion_id")
    records = []
    for motion in sorted(catalog.table("motions"), key=lambda m: m["motion_id"]):
        motion_id = motion["motion_id"]
        node_ids = sorted(
            {t["node_id"] for t in tags.get(motion_id, []) if t["node_id"] in order},
            key=order.__getitem__,
        )
        records.append(
            {
                **motion,
                "subjects": sorted(s["subject_id"] for s in subjects.get(motion_id, [])),
                "objects": sorted(o["object_id"] for o in objects.get(motion_id, [])),
                "tags": node_ids,
                "fit": sorted(fits.get(motion_id, []), key=lambda f: f["subject_id"]),
                "stages": sorted(stages.get(motion_id, []),
                                 key=lambda s: MOTION_STAGES.index(s["stage"])),
                "fit_error_m": fit_errors[motion_id],
                "files": sorted(files.get(motion_id, []), key=lambda f: f["path"]),
            }
        )
    return records


def tag_counts(records: Sequence[Mapping], tree: Tree) -> dict[str, int]:
    """Motions per tree node, counting a motion under a node when it has the node or any
    descendant (every node of the tree, zero included)."""
    members: dict[str, set[str]] = {n.id: set() for n in tree.nodes}
    for record in records:
        for node_id in record["tags"]:
            for hit in (node_id, *tree.ancestors(node_id)):
                members[hit].add(record["motion_id"])
    return {node_id: len(found) for node_id, found in members.items()}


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


def search_index(records: Sequence[Mapping], tree: Tree, catalog: Catalog) -> dict:
    """The compact index the in-browser list and query evaluator read.

    ``nodes``: ``[id, label, parent index or -1, synonyms]`` in tree order; ``motions``: per
    motion its id, comment, date, duration ``d`` (s), subject and object ids, tag node indices,
    flags (video, force, IMU), number of subjects, institution and project ids, fit error ``e``
    (m; the record's ``fit_error_m``, as the query facet ``error``) and status; ``subjects``:
    id -> [sex, age (years), height (m), mass (kg)]; ``objects``: id -> label; ``institutions``
    and ``projects``: id -> name.
    """
    position = {node.id: n for n, node in enumerate(tree.nodes)}
    nodes = [
        [n.id, n.label, -1 if n.parent is None else position[n.parent], list(n.synonyms)]
        for n in tree.nodes
    ]
    motions = [
        {
            "id": r["motion_id"],
            "c": r["comment"] or "",
            "dt": r["date"] or "",
            "d": r["duration_s"],
            "s": r["subjects"],
            "o": r["objects"],
            "t": [position[t] for t in r["tags"]],
            "v": int(bool(r["has_video"])),
            "f": int(bool(r["has_force"])),
            "m": int(bool(r["has_imu"])),
            "n": r["n_subjects"],
            "i": r["institution_id"],
            "p": r["project_id"],
            "e": r["fit_error_m"],
            "st": r["status"],
        }
        for r in records
    ]
    return {
        "nodes": nodes,
        "motions": motions,
        "subjects": {
            s["subject_id"]: [s["sex"], s["age_years"], s["height_m"], s["mass_kg"]]
            for s in catalog.table("subjects")
        },
        "objects": {o["object_id"]: o["label"] for o in catalog.table("objects")},
        "institutions": {i["institution_id"]: i["name"] for i in catalog.table("institutions")},
        "projects": {p["project_id"]: p["name"] for p in catalog.table("projects")},
    }

