"""Reconstruction of a batch of motions: subjects by marker IK on their scaled MMM models,
objects as 6-D poses (:func:`motiondb.recon.reconstruct.reconstruct_motion`)."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pyarrow.parquet as pq

from motiondb.db import tables
from motiondb.formats.mmm import write_mmm
from motiondb.jobs.batches import BatchOutcome, MotionRun, fingerprint, public_roots, run_batch
from motiondb.jobs.calibrate import SessionRun
from motiondb.layout import Layout
from motiondb.manifest import Manifest, read_manifest
from motiondb.options import Reconstruction
from motiondb.recon.reconstruct import RECONSTRUCTION_TABLES, fit_problems, reconstruct_motion
from motiondb.recon.session import read_calibration
from motiondb.stage import StageStatus, guarded, write_status

STAGE = "reconstruct"
READS = ("markers", "sensor_frames")
"""The per-motion tables of ingestion that reconstruction reads (besides the manifest)."""


@dataclass(frozen=True)
class ReconstructJob:
    """What every motion of a reconstruction batch shares: the results, the options, the
    digest of the project files it reads (model, marker sets: ``shared``), ingestion's runs
    and the calibrate job's sessions (motiondb.jobs.calibrate)."""

    layout: Layout
    options: Reconstruction
    shared: str
    ingested: Mapping[str, MotionRun]
    timeout_s: float | None
    log: logging.Logger
    sessions: Mapping[tuple[str, str], SessionRun] = field(default_factory=dict)

    def _calibrated(self, manifest: Manifest) -> dict[str, SessionRun]:
        """The motion's subjects that have an ok calibration of its session."""
        session = manifest.session or manifest.date or ""
        found = {s.id: self.sessions.get((s.id, session)) for s in manifest.subjects}
        return {k: run for k, run in found.items() if run is not None and run.status == "ok"}

    def fingerprint(self, motion_id: str) -> str:
        """The manifest's capture digest, the checksums of the tables read and of the
        calibrations used, the options."""
        manifest = read_manifest(self.layout.manifest(motion_id))
        outputs = self.ingested[motion_id].outputs
        used = {k: run.outputs.get(".json") for k, run in self._calibrated(manifest).items()}
        return fingerprint(STAGE, self.shared, self.options, manifest.capture_digest(),
                           [outputs.get(f"{name}.parquet") for name in READS], sorted(used.items()))

    def run(self, motion_id: str) -> str:
        """Reconstruct one motion; write its tables, MMM file and status; its status."""
        layout = self.layout
        manifest = read_manifest(layout.manifest(motion_id))
        roots = public_roots(layout, manifest.raw_root)

        def work():
            calibrations = {
                subject_id: read_calibration(layout.calibration(
                    subject_id, run.session).read_text(encoding="utf-8"))
                for subject_id, run in self._calibrated(manifest).items()}
            produced, motions, fits = reconstruct_motion(
                manifest, pq.read_table(layout.motion_table(motion_id, "markers")),
                self.options.ik, calibrations, self.options.object_max_gap_s,
                pq.read_table(layout.motion_table(motion_id, "sensor_frames")),
            )
            write_mmm(layout.mmm(motion_id), motions)
            return produced, fits

        if not manifest.ok:
            done, status = None, StageStatus(motion_id, STAGE, "skipped", "ingestion failed")
        else:
            done, status = guarded(motion_id, STAGE, work, self.log, timeout_s=self.timeout_s,
                                   roots=roots)
        produced, fits = done or ({name: tables.empty(name) for name in RECONSTRUCTION_TABLES},
                                  [])
        if done is None:
            write_mmm(layout.mmm(motion_id), [])
        elif problems := fit_problems(fits):
            status = StageStatus(motion_id, STAGE, "failed", "; ".join(problems))
        for name in RECONSTRUCTION_TABLES:
            tables.write_table(layout.motion_table(motion_id, name), produced[name])
        write_status(layout.status(motion_id, STAGE), status)
        for fit in fits:
            fitted = fit.fit.fitted
            error_mm = 1e3 * np.nanmean(fit.fit.mean_error_m) if fitted.any() else float("nan")
            self.log.info("motion %s subject %s: %d/%d frames fitted, mean marker error %.1f mm,"
                          " %.0f frames/s", motion_id, fit.subject_id, fitted.sum(), fitted.size,
                          error_mm, fitted.size / max(fit.seconds, 1e-9))
        if status.status != "ok":
            self.log.error("motion %s: reconstruction %s: %s", motion_id, status.status,
                           status.error)
        return status.status

    def batch(self, motion_ids: Sequence[str]) -> BatchOutcome:
        """Reconstruct the motions whose inputs changed."""
        return run_batch(self.layout, STAGE, motion_ids, self.fingerprint, self.run, self.log)
