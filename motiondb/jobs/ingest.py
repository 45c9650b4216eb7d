"""Ingestion of a batch of motions: each motion's metadata, C3D file and videos into its
manifest and per-motion tables of the capture (:func:`motiondb.raw.ingest.ingest_motion`)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

from motiondb.db import tables
from motiondb.errors import DatasetError, InputError
from motiondb.jobs.batches import BatchOutcome, fingerprint, run_batch
from motiondb.layout import Layout, stage_tables
from motiondb.manifest import write_manifest
from motiondb.raw import markersets
from motiondb.raw.ingest import failed_ingest, ingest_motion
from motiondb.raw.loader import load_object, load_subject
from motiondb.raw.planning import PlannedInputs, planned_inputs
from motiondb.stage import guarded, public_message
from motiondb.taxonomy import Tree

STAGE = "ingest"


@cache
def _object_mesh(root: Path, definition: Path) -> tuple[Path, ...]:
    """The mesh file an object file names (none when the file has problems: ingestion
    reports them)."""
    try:
        return (load_object(root, definition.stem).mesh_source,)
    except InputError:
        return ()


def raw_inputs(root: str | Path, motion_id: str,
               spec: PlannedInputs | None = None) -> tuple[Path, ...]:
    """Raw files one motion's ingestion reads, as named below ``root``: its motion.yaml, its
    files, static trials, videos and their blur override files, the subjects, objects (and
    their meshes) and dataset marker sets it names (``spec``: the motion's planned inputs when
    already read). A motion with problems still gets the inputs it names, so that fixing them
    reruns it."""
    root = Path(root)
    spec = spec or planned_inputs(root, motion_id)
    meshes = [m for p in spec.definitions if p.parent.name == "objects"
              for m in _object_mesh(root, p)]
    return (root / "motions" / motion_id / "motion.yaml",
            *sorted({*spec.files, *spec.videos}), *spec.definitions, *meshes)


def _stat(path: Path) -> list[int] | None:
    try:
        info = path.stat()
    except OSError:
        return None
    return [info.st_size, info.st_mtime_ns]


@dataclass(frozen=True)
class IngestJob:
    """What every motion of an ingestion batch shares: the raw dataset, the results, the
    tree, the time limit, and the digest of the project files ingestion reads (schemas,
    marker sets, taxonomy: ``shared``)."""

    raw: Path
    layout: Layout
    tree: Tree
    shared: str
    timeout_s: float | None
    log: logging.Logger

    def fingerprint(self, motion_id: str) -> str:
        """Size and modification time of the raw files the motion reads (re-reading them is
        ingestion's own cost; later stages fingerprint the checksums in the manifest)."""
        files = (self.raw / "dataset.yaml", *raw_inputs(self.raw, motion_id))
        return fingerprint(STAGE, self.shared,
                           [[p.relative_to(self.raw).as_posix(), _stat(p)] for p in files])

    def run(self, motion_id: str) -> str:
        """Ingest one motion; write its tables and manifest; its status."""
        roots = ((self.raw, "raw"), (self.layout.root, "derived"))

        def work():
            documents = markersets.dataset_documents(self.raw)
            return ingest_motion(
                self.raw,
                motion_id,
                resolve_tag=self.tree.resolve,
                marker_sets=markersets.labels(documents),
                documents={k: v for k, v in documents.items()
                           if not isinstance(v, DatasetError)},
                object_model=lambda object_id: load_object(self.raw, object_id),
                subject=lambda subject_id: load_subject(self.raw, subject_id),
            )

        result, status = guarded(motion_id, STAGE, work, self.log, timeout_s=self.timeout_s,
                                 roots=roots)
        result = result or failed_ingest(motion_id, status.error)
        for name in stage_tables(STAGE):
            tables.write_table(self.layout.motion_table(motion_id, name), result.tables[name])
        manifest = result.manifest
        manifest = replace(manifest, error=manifest.error and public_message(manifest.error, roots),
                           warnings=tuple(public_message(w, roots) for w in manifest.warnings))
        write_manifest(self.layout.manifest(motion_id), manifest)
        for warning in manifest.warnings:
            self.log.warning("motion %s: %s", motion_id, warning)
        if manifest.ok:
            self.log.info("motion %s: ok, %d frames at %.0f Hz, %d warnings", motion_id,
                          manifest.n_frames, manifest.rate_hz, len(manifest.warnings))
        else:
            self.log.error("motion %s: FAILED: %s", motion_id, manifest.error)
        return manifest.status

    def batch(self, motion_ids: Sequence[str]) -> BatchOutcome:
        """Ingest the motions whose raw files changed."""
        return run_batch(self.layout, STAGE, motion_ids, self.fingerprint, self.run, self.log)
