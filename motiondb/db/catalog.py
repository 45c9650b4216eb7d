"""Dataset-wide tables: the raw dataset's metadata joined with every motion's ingestion result.

Only public fields reach these tables: subjects' ``private`` data never does, and the files
table lists every file with its visibility so that later stages publish only public ones.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.db import tables
from motiondb.errors import InputError
from motiondb.files import sha256
from motiondb.layout import METADATA_TABLES, Layout
from motiondb.manifest import Manifest, read_manifest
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
    statuses: Sequence[StageStatus],
    layout: Layout,
    per_motion: Mapping[str, Path],
) -> dict[str, list[dict]]:
    """Rows of the motion-level tables for one motion's manifest and stage statuses.

    Only public files are listed; derived files inherit the visibility of the C3D file."""
    motion_id = manifest.motion_id
    status, failed_stage, error = motion_outcome(statuses)
    visibility = manifest.data_visibility
    rows: dict[str, list[dict]] = {
        "motions": [
            {
                "motion_id": motion_id,
                "date": manifest.date,
                "institution_id": manifest.institution,
                "project_id": manifest.project,
                "comment": manifest.comment,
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
    rows["motion_tags"] = [{"motion_id": motion_id, "node_id": t} for t in manifest.tags]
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
        for name, path in sorted(per_motion.items()):
            files.append(
                {
                    "motion_id": motion_id,
                    "path": layout.public(path),
                    "kind": name,
                    "bytes": path.stat().st_size,
                    "sha256": sha256(path),
                    "visibility": "public",
                    "originated_from": c3d_path,
                }
            )
    rows["files"] = files
    return rows


def _public_frames(name: str, table: pa.Table, visibility: str | None) -> pa.Table:
    """The rows of a motion's per-motion table that may be published: frame data only when
    the C3D file is public, videos only when the video is."""
    if name == "videos":
        return table.filter(pc.equal(table["visibility"], "public"))
    return table if visibility == "public" else table.slice(0, 0)


def _motion_failure(motion_id: str, error: str) -> tuple[Manifest, list[StageStatus]]:
    """Manifest and statuses of a motion whose results cannot be read back."""
    status = StageStatus(motion_id, "ingest", "failed", error)
    return Manifest(motion_id, "failed", error), [status]


def build_tables(
    raw_root: str | Path,
    results_root: str | Path,
    info: DatasetInfo,
    manifests: Sequence[Path],
    statuses: Mapping[str, Sequence[Path]],
    per_motion: Mapping[str, Sequence[Path]],
    tree: Tree,
) -> tuple[dict[str, pa.Table], list[dict]]:
    """All dataset tables and the list of failures (motion id or None, stage, error).

    ``manifests`` are the motions' manifests (also ingestion's status); ``statuses`` maps each
    later stage to the motions' status files and ``per_motion`` each per-motion table name to
    the motions' Parquet files (both in the order of ``manifests``). A motion whose files
    cannot be read back is that motion's failure; the others are unaffected.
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
    collected: dict[str, list[dict]] = {}
    frames: dict[str, list[pa.Table]] = {name: [] for name in per_motion}
    for i, manifest_path in enumerate(manifests):
        paths = {name: Path(files[i]) for name, files in per_motion.items()}
        motion_id = Path(manifest_path).parent.name
        try:
            manifest = read_manifest(manifest_path)
            stages = [read_status(manifest_path)] + [read_status(files[i])
                                                     for files in statuses.values()]
            rows = _motion_rows(manifest, stages, layout, paths)
            tables_of = {name: _public_frames(name, pq.read_table(path), manifest.data_visibility)
                         for name, path in paths.items()}
        except (OSError, ValueError, KeyError, TypeError, pa.ArrowException, InputError) as exc:
            manifest, stages = _motion_failure(motion_id, f"results cannot be read back: {exc}")
            rows = _motion_rows(manifest, stages, layout, {})
            tables_of = {}
        for name, table_rows in rows.items():
            collected.setdefault(name, []).extend(table_rows)
        for name, table in tables_of.items():
            frames[name].append(table)
        failures += [{"motion_id": s.motion_id, "stage": s.stage, "error": s.error}
                     for s in stages if s.status == "failed"]
    for name in METADATA_TABLES[METADATA_TABLES.index("motions"):]:
        out[name] = _rows(name, collected.get(name, []))
    for name, parts in frames.items():
        out[name] = (
            pa.concat_tables(parts).cast(tables.TABLES[name].schema)
            if parts
            else tables.empty(name)
        )
    out["fit_quality"] = fit_quality(out["fit_summary"], out["motion_tags"], tree)
    return out, failures


def motion_category(node_ids: Sequence[str], tree: Tree) -> str:
    """A motion's category: the label of its most specific ``motion/...`` tag."""
    candidates = [n for n in node_ids if tree.path(n).startswith("motion/")]
    if not candidates:
        return "untagged"
    deepest = max(candidates, key=lambda n: (tree.depth(n), tree.path(n)))
    return tree.node(deepest).label


def fit_quality(fit_summary: pa.Table, motion_tags: pa.Table, tree: Tree) -> pa.Table:
    """Fit quality by motion category: frame-weighted mean error and mean worst frame."""
    tags: dict[str, list[str]] = {}
    for motion, node in zip(motion_tags["motion_id"].to_pylist(),
                            motion_tags["node_id"].to_pylist(), strict=True):
        tags.setdefault(motion, []).append(node)
    groups: dict[str, list[dict]] = {}
    for row in fit_summary.to_pylist():
        if row["frames_fitted"]:
            groups.setdefault(motion_category(tags.get(row["motion_id"], []), tree),
                              []).append(row)
    rows = []
    for category, members in sorted(groups.items()):
        frames = sum(m["frames_fitted"] for m in members)
        rows.append({
            "category": category, "motions": len(members), "frames": frames,
            "mean_error_m": sum(m["mean_error_m"] * m["frames_fitted"] for m in members) / frames,
            "worst_frame_error_m": sum(m["worst_frame_error_m"] for m in members) / len(members),
        })
    return _rows("fit_quality", rows)
