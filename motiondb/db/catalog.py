"""Dataset-wide tables: the raw dataset's metadata joined with every motion's ingestion result.

Only public fields reach these tables: subjects' ``private`` data never does, and the files
table lists every file with its visibility so that later stages publish only public ones.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.db import tables
from motiondb.errors import InputError
from motiondb.files import sha256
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


def c3d_visibility(summary: Mapping) -> str | None:
    """Visibility of a motion's C3D file, which its derived data inherit (None: unknown)."""
    files = (summary.get("spec") or {}).get("files", [])
    return next((f["visibility"] for f in files if f["kind"] == "c3d"), None)


def motion_outcome(statuses: Sequence[StageStatus]) -> tuple[str, str | None, str | None]:
    """(status, failed stage, error) of a motion from its stages in pipeline order."""
    failed = next((s for s in statuses if s.status == "failed"), None)
    if failed is None:
        return "ok", None, None
    return "failed", failed.stage, failed.error


def _motion_rows(
    summary: Mapping,
    statuses: Sequence[StageStatus],
    results_root: Path,
    raw_root: Path,
    per_motion: Mapping[str, Path],
) -> dict[str, list[dict]]:
    """Rows of the motion-level tables for one motion's ingestion summary and stage statuses.

    Only public files are listed; derived files inherit the visibility of the C3D file."""
    spec = summary.get("spec") or {}
    motion_id = summary["motion_id"]
    entities = summary.get("entities", [])
    analog_channels = summary.get("analog_channels", [])
    status, failed_stage, error = motion_outcome(statuses)
    visibility = c3d_visibility(summary)
    rows: dict[str, list[dict]] = {
        "motions": [
            {
                "motion_id": motion_id,
                "date": spec.get("date"),
                "institution_id": spec.get("institution"),
                "project_id": spec.get("project"),
                "comment": spec.get("comment"),
                "status": status,
                "failed_stage": failed_stage,
                "error": error,
                "data_visibility": visibility,
                "rate_hz": summary.get("rate_hz"),
                "n_frames": summary.get("n_frames"),
                "duration_s": summary.get("duration_s"),
                "n_subjects": len(spec.get("subjects", [])),
                "n_objects": len(spec.get("objects", [])),
                "has_video": bool(summary.get("videos")),
                "has_force": bool(summary.get("rows", {}).get("force_plates"))
                or any(unit == "N" for unit in analog_channels),
                "has_imu": bool(summary.get("rows", {}).get("imu")),
            }
        ],
        "motion_stages": [
            {"motion_id": motion_id, "stage": s.stage, "status": s.status, "error": s.error}
            for s in statuses
        ],
    }
    facts = {(e["kind"], e["id"]): e for e in entities}
    rows["motion_subjects"] = [
        {
            "motion_id": motion_id,
            "subject_id": s["id"],
            "marker_set": s.get("marker_set"),
            "prefix": s.get("prefix", ""),
            "detected_marker_set": facts.get(("subject", s["id"]), {}).get("detected_marker_set"),
            "n_markers": facts.get(("subject", s["id"]), {}).get("n_markers"),
        }
        for s in spec.get("subjects", [])
    ]
    rows["motion_objects"] = [
        {
            "motion_id": motion_id,
            "object_id": o["id"],
            "prefix": o.get("prefix", ""),
            "n_markers": facts.get(("object", o["id"]), {}).get("n_markers"),
        }
        for o in spec.get("objects", [])
    ]
    rows["motion_tags"] = [{"motion_id": motion_id, "node_id": t} for t in spec.get("tags", [])]
    files = []
    c3d_path = None
    for f in spec.get("files", []):
        relative = f"raw/motions/{motion_id}/{f['path']}"
        if f["kind"] == "c3d":
            c3d_path = relative
        if f["visibility"] != "public":
            continue
        facts = summary["checksums"][f["path"]]  # read by ingestion, where its links lead
        files.append(
            {
                "motion_id": motion_id,
                "path": relative,
                "kind": f["kind"],
                "bytes": facts["bytes"],
                "sha256": facts["sha256"],
                "visibility": f["visibility"],
                "originated_from": None,
            }
        )
    if summary["status"] == "ok" and visibility == "public":
        for name, path in sorted(per_motion.items()):
            derived = "derived/" + path.relative_to(results_root).as_posix()
            files.append(
                {
                    "motion_id": motion_id,
                    "path": derived,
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


def _motion_failure(motion_id: str, error: str) -> tuple[dict, list[StageStatus]]:
    """Summary and statuses of a motion whose results cannot be read back."""
    status = StageStatus(motion_id, "ingest", "failed", error)
    return {"motion_id": motion_id, "status": "failed", "error": error}, [status]


def build_tables(
    raw_root: str | Path,
    results_root: str | Path,
    info: DatasetInfo,
    summaries: Sequence[Path],
    statuses: Mapping[str, Sequence[Path]],
    per_motion: Mapping[str, Sequence[Path]],
    tree: Tree,
) -> tuple[dict[str, pa.Table], list[dict]]:
    """All dataset tables and the list of failures (motion id or None, stage, error).

    ``summaries`` are the motions' ``ingest.json`` files; ``statuses`` maps each later stage to
    the motions' status files and ``per_motion`` each per-motion table name to the motions'
    Parquet files (both in the order of ``summaries``). A motion whose files cannot be read
    back is that motion's failure; the others are unaffected.
    """
    raw_root, results_root = Path(raw_root), Path(results_root)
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
    for i, summary_path in enumerate(summaries):
        paths = {name: Path(files[i]) for name, files in per_motion.items()}
        motion_id = Path(summary_path).parent.name
        try:
            summary = json.loads(Path(summary_path).read_text(encoding="utf-8"))
            stages = [read_status(summary_path)] + [read_status(files[i])
                                                    for files in statuses.values()]
            rows = _motion_rows(summary, stages, results_root, raw_root, paths)
            visibility = c3d_visibility(summary)
            tables_of = {name: _public_frames(name, pq.read_table(path), visibility)
                         for name, path in paths.items()}
        except (OSError, ValueError, KeyError, TypeError, pa.ArrowException) as exc:
            summary, stages = _motion_failure(motion_id, f"results cannot be read back: {exc}")
            rows = _motion_rows(summary, stages, results_root, raw_root, {})
            tables_of = {}
        for name, table_rows in rows.items():
            collected.setdefault(name, []).extend(table_rows)
        for name, table in tables_of.items():
            frames[name].append(table)
        failures += [{"motion_id": s.motion_id, "stage": s.stage, "error": s.error}
                     for s in stages if s.status == "failed"]
    for name in ("motions", "motion_stages", "motion_subjects", "motion_objects", "motion_tags",
                 "files"):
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
