"""Ingestion of a batch of motions: each motion's metadata, C3D file and videos into its
manifest and per-motion tables of the capture (:func:`motiondb.raw.ingest.ingest_motion`)."""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

from motiondb.db import tables
from motiondb.errors import DatasetError, InputError
from motiondb.jobs.batches import RECORD_FORMAT, BatchOutcome, fingerprint, run_batch, stamp
from motiondb.layout import Layout, stage_tables
from motiondb.manifest import MANIFEST_FORMAT, write_manifest
from motiondb.raw import markersets
from motiondb.raw.folder import RawFolder
from motiondb.raw.ingest import failed_ingest, ingest_motion
from motiondb.raw.loader import load_object, load_subject
from motiondb.raw.planning import PlannedInputs, planned_inputs
from motiondb.stage import STATUS_FORMAT, guarded, public_message

STAGE = "ingest"
# what an ingest job writes, by format: results of another format are made again (its trigger)
OUTPUT_FORMATS = {"record": RECORD_FORMAT, "manifest": MANIFEST_FORMAT, "status": STATUS_FORMAT}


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


def ingest_files(root: str | Path, motion_id: str, spec: PlannedInputs) -> tuple[Path, ...]:
    """The raw files besides its motion.yaml whose size and modification time a motion's
    ingestion reruns on: dataset.yaml and the files of :func:`raw_inputs`."""
    root = Path(root)
    return (root / "dataset.yaml", *raw_inputs(root, motion_id, spec)[1:])


def trigger(root: str | Path, motion_id: str, spec: PlannedInputs) -> list:
    """What the ingestion of a motion reruns on (its entry in the batch's trigger file,
    motiondb.jobs.batches.update_trigger): what its motion.yaml says about the capture, and
    the stamps of its :func:`ingest_files` (named below ``root``), as its fingerprint has them."""
    root = Path(root)
    return [spec.capture, [[_below(root, p), stamp(p)]
                           for p in ingest_files(root, motion_id, spec)]]


def _below(root: Path, path: Path) -> str:
    """A path as named below ``root`` (others whole; on strings: planning names 10,000s)."""
    text, prefix = str(path), f"{root}{os.sep}"
    return text[len(prefix):].replace(os.sep, "/") if text.startswith(prefix) else text


@dataclass(frozen=True)
class IngestJob:
    """What every motion of an ingestion batch shares: the raw dataset, the results, the time
    limit, and the digest of the project files ingestion reads (schemas, marker sets:
    ``shared``)."""

    raw: Path
    layout: Layout
    shared: str
    timeout_s: float | None
    log: logging.Logger

    def fingerprint(self, motion_id: str) -> str:
        """What the motion.yaml says about the capture, and size and modification time of the
        other raw files the motion reads (re-reading them is ingestion's own cost; later stages
        fingerprint the checksums in the manifest)."""
        spec = planned_inputs(self.raw, motion_id)
        return fingerprint(STAGE, self.shared, MANIFEST_FORMAT, spec.capture,
                           [[str(p), stamp(p)] for p in ingest_files(self.raw, motion_id, spec)])

    def run(self, motion_id: str, folder: RawFolder) -> str:
        """Ingest one motion (``folder``: the raw folder as the batch listed it); write its
        tables and manifest; its status."""
        roots = ((self.raw, "raw"), (self.layout.root, "derived"))

        def work():
            documents = markersets.dataset_documents(self.raw)
            return ingest_motion(
                self.raw,
                motion_id,
                marker_sets=markersets.labels(documents),
                documents={k: v for k, v in documents.items()
                           if not isinstance(v, DatasetError)},
                object_model=lambda object_id: load_object(self.raw, object_id),
                subject=lambda subject_id: load_subject(self.raw, subject_id),
                folder=folder,
            )

        result, status = guarded(motion_id, STAGE, work, self.log, timeout_s=self.timeout_s,
                                 roots=roots)
        result = result or failed_ingest(motion_id, status.error)
        for name in stage_tables(STAGE):
            tables.write_table(self.layout.motion_table(motion_id, name), result.tables[name])
        static = self.layout.static_markers(motion_id)
        if result.static_markers is None:
            static.unlink(missing_ok=True)
        else:
            tables.write_table(static, result.static_markers)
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
        """Ingest the motions whose raw files changed; the raw folder is listed once (a
        listing per motion would make a batch's cost grow with the dataset's size)."""
        folder = RawFolder(self.raw)
        return run_batch(self.layout, STAGE, motion_ids, self.fingerprint,
                         lambda motion_id: self.run(motion_id, folder), self.log)
