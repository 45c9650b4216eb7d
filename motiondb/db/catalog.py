"""Dataset-wide tables: the raw dataset's metadata joined with every motion's ingestion result.

Only public fields reach these tables: subjects' ``private`` data never does, and the files
table lists every file with its visibility so that later stages publish only public ones.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from motiondb.db import tables
from motiondb.db.parts import PartReader, PartWriter, merge
from motiondb.errors import InputError
from motiondb.jobs.batches import MotionRun, fingerprint
from motiondb.layout import (
    DESCRIBE,
    METADATA_TABLES,
    MOTION_STAGES,
    PER_MOTION_TABLES,
    STAGES,
    Layout,
)
from motiondb.manifest import Manifest, read_manifest
from motiondb.raw.description import Description
from motiondb.raw.folder import OBJECTS_DIR, SUBJECTS_DIR
from motiondb.raw.loader import load_object, load_subject
from motiondb.raw.planning import definition_files
from motiondb.raw.records import DatasetInfo, ObjectModel, Subject
from motiondb.stage import StageStatus, read_status
from motiondb.taxonomy import Tree


def _rows(name: str, rows: Sequence[Mapping]) -> pa.Table:
    columns = {f.name: [row.get(f.name) for row in rows] for f in tables.TABLES[name].schema}
    return tables.to_arrow(name, columns)


def _metadata_tables(
    info: DatasetInfo, subjects: Sequence[Subject], objects: Sequence[ObjectModel]
) -> dict[str, pa.Table]:
    anthropometrics = [
        {"subject_id": s.id, "measurement": name.removesuffix("_m"), "value_m": value}
        for s in subjects
        for name, value in s.anthropometrics.public_dict().items()
        if value is not None
    ]
    return {
        "dataset": _rows("dataset", [{
            "name": info.name, "version": info.version, "license": info.license,
            "citation": info.citation.text, "doi": info.citation.doi,
            "description": info.description, "homepage": info.homepage,
        }]),
        "institutions": _rows(
            "institutions",
            [
                {"institution_id": i.id, "name": i.name, "country": i.country}
                for i in info.institutions
            ],
        ),
        "projects": _rows(
            "projects",
            [
                {"project_id": p.id, "name": p.name, "institution_id": p.institution}
                for p in info.projects
            ],
        ),
        "subjects": _rows(
            "subjects",
            [
                {
                    "subject_id": s.id,
                    "sex": s.sex,
                    "age_years": s.age_years,
                    "height_m": s.height_m,
                    "mass_kg": s.mass_kg,
                }
                for s in subjects
            ],
        ),
        "anthropometrics": _rows("anthropometrics", anthropometrics),
        "objects": _rows(
            "objects",
            [
                {
                    "object_id": o.id,
                    "label": o.label,
                    "kind": o.kind,
                    "mass_kg": o.mass_kg,
                    "mesh": o.mesh,
                    "n_markers": len(o.markers),
                    "description": o.description,
                }
                for o in objects
            ],
        ),
        "object_markers": _rows(
            "object_markers",
            [
                {
                    "object_id": o.id,
                    "marker": m.name,
                    "x_m": m.position_m[0],
                    "y_m": m.position_m[1],
                    "z_m": m.position_m[2],
                }
                for o in objects
                for m in o.markers
            ],
        ),
    }


def motion_outcome(statuses: Sequence[StageStatus]) -> tuple[str, str | None, str | None]:
    """(status, failed stage, error) of a motion from its stages in pipeline order."""
    failed = next((s for s in statuses if s.status == "failed"), None)
    if failed is None:
        return "ok", None, None
    return "failed", failed.stage, failed.error


def _motion_rows(
    manifest: Manifest,
    description: Description,
    statuses: Sequence[StageStatus],
    layout: Layout,
    per_motion: Mapping[str, tuple[Path, str]],
) -> dict[str, list[dict]]:
    """Rows of the motion-level tables for one motion's manifest, description and stage
    statuses (the description's status follows ingestion's).

    Only public files are listed; derived files inherit the visibility of the C3D file."""
    motion_id = manifest.motion_id
    described = {DESCRIBE: StageStatus(motion_id, DESCRIBE, description.status,
                                       description.error)}
    by_stage = {s.stage: s for s in statuses} | described
    statuses = [by_stage[stage] for stage in MOTION_STAGES if stage in by_stage]
    status, failed_stage, error = motion_outcome(statuses)
    visibility = manifest.data_visibility
    rows: dict[str, list[dict]] = {
        "motions": [
            {
                "motion_id": motion_id,
                "date": manifest.date,
                "institution_id": manifest.institution,
                "project_id": manifest.project,
                "comment": description.comment,
                "status": status,
                "failed_stage": failed_stage,
                "error": error,
                "data_visibility": visibility,
                "rate_hz": manifest.rate_hz,
                "n_frames": manifest.n_frames,
                "duration_s": manifest.duration_s,
                "n_subjects": len(manifest.subjects),
                "n_objects": len(manifest.objects),
                "has_video": bool(manifest.videos),
                "has_force": bool(manifest.rows.get("force_plates"))
                or any(unit == "N" for unit in manifest.analog_units),
                "has_imu": bool(manifest.rows.get("imu")),
            }
        ],
        "motion_stages": [
            {"motion_id": motion_id, "stage": s.stage, "status": s.status, "error": s.error}
            for s in statuses
        ],
    }
    rows["motion_subjects"] = [
        {
            "motion_id": motion_id,
            "subject_id": s.id,
            "marker_set": s.marker_set,
            "prefix": s.prefix,
            "detected_marker_set": s.detected_marker_set,
            "n_markers": s.n_markers,
        }
        for s in manifest.subjects
    ]
    rows["motion_objects"] = [
        {"motion_id": motion_id, "object_id": o.id, "prefix": o.prefix, "n_markers": o.n_markers}
        for o in manifest.objects
    ]
    rows["motion_tags"] = [{"motion_id": motion_id, "node_id": t} for t in description.tags]
    files = []
    c3d_path = manifest.c3d.public_path(motion_id) if manifest.c3d else None
    for f in manifest.files:
        if f.visibility != "public":
            continue
        files.append(
            {
                "motion_id": motion_id,
                "path": f.public_path(motion_id),
                "kind": f.kind,
                "bytes": f.bytes,  # read by ingestion, where its links lead
                "sha256": f.sha256,
                "visibility": f.visibility,
                "originated_from": None,
            }
        )
    if manifest.ok and visibility == "public":
        for name, (path, digest) in sorted(per_motion.items()):
            files.append(
                {
                    "motion_id": motion_id,
                    "path": layout.public(path),
                    "kind": name,
                    "bytes": path.stat().st_size,
                    "sha256": digest,
                    "visibility": "public",
                    "originated_from": c3d_path,
                }
            )
    rows["files"] = files
    return rows


def _motion_failure(motion_id: str, error: str) -> tuple[Manifest, list[StageStatus]]:
    """Manifest and statuses of a motion whose results cannot be read back."""
    status = StageStatus(motion_id, "ingest", "failed", error)
    return Manifest(motion_id, "failed", error), [status]


MOTION_TABLES = METADATA_TABLES[METADATA_TABLES.index("motions"):]
"""The tables made motion by motion (their rows of a motion are kept between builds by key)."""


@dataclass(frozen=True)
class KnownRows:
    """What the last build made: each motion's key (:func:`motion_key`) and its files of the
    MOTION_TABLES (table name -> file, rows in motion order), read a row group at a time."""

    keys: Mapping[str, str] = field(default_factory=dict)
    files: Mapping[str, Path] = field(default_factory=dict)

    def readers(self) -> dict[str, PartReader]:
        """A reader of each known table; none when one is missing, unreadable or of other
        columns (every motion is built again)."""
        if not set(MOTION_TABLES) <= set(self.files):
            return {}
        try:
            return {name: PartReader(self.files[name], tables.TABLES[name].schema)
                    for name in MOTION_TABLES}
        except (OSError, ValueError, pa.ArrowException):
            return {}


def known_rows(keys: Mapping[str, str], files: Mapping[str, Path]) -> KnownRows:
    """The last build's keys with its files of the MOTION_TABLES."""
    return KnownRows(dict(keys), {name: Path(files[name]) for name in MOTION_TABLES})


def motion_key(motion_id: str, runs: Mapping[str, Mapping[str, MotionRun]],
               description: Description, unreadable: str | None) -> str:
    """What a motion's rows are made from: its stages' runs (status, fingerprint and the
    SHA-256 of every file each wrote: manifest, statuses, per-motion tables), its description
    and why its results could not be read back (MotionDB's version included)."""
    stages = [runs[stage].get(motion_id) for stage in STAGES]
    return fingerprint("tables", [r and [r.status, r.fingerprint, r.outputs] for r in stages],
                       [description.status, description.error, description.tags,
                        description.comment], unreadable)


FLUSH_MOTIONS = 1000  # motions built again whose rows are made Arrow tables at once


def build_tables(
    raw_root: str | Path,
    results_root: str | Path,
    info: DatasetInfo,
    runs: Mapping[str, Mapping[str, MotionRun]],
    descriptions: Mapping[str, Description],
    unreadable: Mapping[str, str],
    fit_summary: pa.Table,
    tree: Tree,
    paths: Mapping[str, str | Path],
    known: KnownRows | None = None,
) -> tuple[dict[str, pa.Table], list[dict], dict[str, str]]:
    """Write the MOTION_TABLES to ``paths`` (table name -> file); return the other dataset
    tables made from metadata (METADATA_TABLES and fit_quality), the list of failures (motion
    id or None, stage, error) and each motion's key.

    ``runs`` maps each per-motion stage to its motions' runs (the batch records); the motions
    are ingestion's. ``descriptions``: the motions' tags and comments (a motion without one is
    that motion's failure). ``unreadable``: motions whose per-motion tables the part jobs could
    not read back (their failure); ``fit_summary``: the partitioned table of fit summaries. A
    motion whose manifest or statuses cannot be read back is that motion's failure; the others
    are unaffected. ``known``: the last build's rows, reused for each motion whose key is
    unchanged (its files are not read again; its rows are copied as they are). Memory: a row
    group per table and the rows of at most FLUSH_MOTIONS motions built again, whatever the
    number of motions; no frame data.
    """
    raw_root, layout = Path(raw_root), Layout(results_root)
    definitions = definition_files(raw_root)  # as the loader lists them
    subject_ids = sorted(p.stem for p in definitions if p.parent.name == SUBJECTS_DIR)
    object_ids = sorted(p.stem for p in definitions if p.parent.name == OBJECTS_DIR)
    subjects, objects, failures = [], [], []
    for subject_id in subject_ids:
        try:
            subjects.append(load_subject(raw_root, subject_id))
        except InputError as exc:
            failures.append({"motion_id": None, "stage": "metadata", "error": str(exc)})
    for object_id in object_ids:
        try:
            objects.append(load_object(raw_root, object_id))
        except InputError as exc:
            failures.append({"motion_id": None, "stage": "metadata", "error": str(exc)})
    out = _metadata_tables(info, subjects, objects)
    known = known or KnownRows()
    keys = _write_motion_tables(layout, runs, descriptions, unreadable, known,
                                {name: Path(paths[name]) for name in MOTION_TABLES})
    stages = pq.read_table(paths["motion_stages"], columns=["motion_id", "stage", "error"],
                           filters=[("status", "=", "failed")])
    failures += stages.to_pylist()
    out["fit_quality"] = fit_quality(
        fit_summary, pq.read_table(paths["motion_tags"], columns=["motion_id", "node_id"]), tree)
    return out, failures, keys


class _MotionRows:
    """The MOTION_TABLES being written: rows of motions made again are held as dicts and
    added as Arrow tables FLUSH_MOTIONS motions at a time (and before known rows are)."""

    def __init__(self, layout: Layout, runs: Mapping[str, Mapping[str, MotionRun]],
                 descriptions: Mapping[str, Description], unreadable: Mapping[str, str],
                 paths: Mapping[str, Path]) -> None:
        self.layout, self.runs = layout, runs
        self.descriptions, self.unreadable = descriptions, unreadable
        self.writers = {name: PartWriter(name, path) for name, path in paths.items()}
        self.pending: dict[str, list[dict]] = {name: [] for name in paths}
        self.made = 0

    def make(self, motion_id: str) -> None:
        """Make a motion's rows again."""
        for name, rows in _built_rows(self.layout, motion_id, self.runs,
                                      _description(self.descriptions, motion_id),
                                      self.unreadable).items():
            self.pending[name].extend(rows)
        self.made += 1
        if self.made % FLUSH_MOTIONS == 0:
            self.flush()

    def flush(self) -> None:
        """Add the rows held."""
        for name, rows in self.pending.items():
            if rows:
                self.writers[name].add(_rows(name, rows))
                rows.clear()


def _description(descriptions: Mapping[str, Description], motion_id: str) -> Description:
    return descriptions.get(motion_id) or Description(
        motion_id, "failed", "no description was recorded: rerun the workflow")


def _write_motion_tables(layout: Layout, runs: Mapping[str, Mapping[str, MotionRun]],
                         descriptions: Mapping[str, Description],
                         unreadable: Mapping[str, str], known: KnownRows,
                         paths: Mapping[str, Path]) -> dict[str, str]:
    """Write the MOTION_TABLES motion by motion (the known rows where a motion's key is the
    known one; all made again when a known table turns out damaged); each motion's key."""
    motion_ids = sorted(runs[STAGES[0]])
    keys = {m: motion_key(m, runs, _description(descriptions, m), unreadable.get(m))
            for m in motion_ids}
    readers = known.readers()
    while True:
        out = _MotionRows(layout, runs, descriptions, unreadable, paths)
        try:
            merge(motion_ids, lambda m: known.keys.get(m) == keys[m], sorted(known.keys),
                  readers, out.writers, out.make, out.flush)
            out.flush()
        except (OSError, ValueError, pa.ArrowException):
            for writer in out.writers.values():
                writer.discard()
            if not readers:
                raise
            readers = {}  # a damaged known table: every motion is made again
            continue
        except BaseException:
            for writer in out.writers.values():
                writer.discard()
            raise
        for writer in out.writers.values():
            writer.close()
        return keys


def _built_rows(layout: Layout, motion_id: str, runs: Mapping[str, Mapping[str, MotionRun]],
                description: Description, unreadable: Mapping[str, str]) -> dict[str, list[dict]]:
    """One motion's rows of the MOTION_TABLES from its manifest, statuses and records."""
    try:
        if motion_id in unreadable:
            raise InputError(layout.motion_dir(motion_id), unreadable[motion_id])
        manifest = read_manifest(layout.manifest(motion_id))
        stages = [read_status(layout.status(motion_id, stage)) for stage in STAGES]
        published = {
            name: (layout.motion_table(motion_id, name),
                   runs[owner][motion_id].outputs[f"{name}.parquet"])
            for name, owner in PER_MOTION_TABLES.items()
        }
        return _motion_rows(manifest, description, stages, layout, published)
    except (OSError, ValueError, KeyError, TypeError, InputError) as exc:
        message = str(exc) if motion_id in unreadable else (
            f"results cannot be read back: {exc}")
        manifest, stages = _motion_failure(motion_id, message)
        return _motion_rows(manifest, description, stages, layout, {})


def motion_category(node_ids: Sequence[str], tree: Tree) -> str:
    """A motion's category: the label of its most specific ``motion/...`` tag."""
    candidates = [n for n in node_ids if tree.path(n).startswith("motion/")]
    if not candidates:
        return "untagged"
    deepest = max(candidates, key=lambda n: (tree.depth(n), tree.path(n)))
    return tree.node(deepest).label


def fit_quality(fit_summary: pa.Table, motion_tags: pa.Table, tree: Tree) -> pa.Table:
    """Fit quality by motion category: frame-weighted mean error over the frames no
    calibration was fitted on (out of sample) and mean worst frame."""
    tags: dict[str, list[str]] = {}
    for motion, node in zip(motion_tags["motion_id"].to_pylist(),
                            motion_tags["node_id"].to_pylist(), strict=True):
        tags.setdefault(motion, []).append(node)
    groups: dict[str, list[dict]] = {}
    for row in fit_summary.to_pylist():
        if row["held_out_frames"]:
            groups.setdefault(motion_category(tags.get(row["motion_id"], []), tree),
                              []).append(row)
    rows = []
    for category, members in sorted(groups.items()):
        frames = sum(m["held_out_frames"] for m in members)
        rows.append({
            "category": category, "motions": len(members), "frames": frames,
            "mean_error_m": sum(m["held_out_mean_error_m"] * m["held_out_frames"]
                                for m in members) / frames,
            "worst_frame_error_m": sum(m["worst_frame_error_m"] for m in members) / len(members),
        })
    return _rows("fit_quality", rows)
