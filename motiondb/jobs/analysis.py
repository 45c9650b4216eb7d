"""Analysis of a batch of motions: centre of mass, whole-body angular momentum, support
contacts and poses, inverse dynamics (:func:`motiondb.analysis.analyse.analyse`)."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import pyarrow.parquet as pq

from motiondb.analysis.analyse import ANALYSIS_TABLES, analyse
from motiondb.analysis.dynamics import DynamicsOptions
from motiondb.db import tables
from motiondb.jobs.batches import BatchOutcome, MotionRun, fingerprint, public_roots, run_batch
from motiondb.layout import Layout
from motiondb.manifest import read_manifest
from motiondb.stage import StageStatus, guarded, read_status, write_status

STAGE = "analysis"
READS = ("root_poses", "joint_angles", "object_poses", "subject_calibration", "sensor_frames")
"""The per-motion tables of reconstruction and ingestion (sensor_frames: force plates and
sensors) that the analysis reads (besides the manifest)."""


@dataclass(frozen=True)
class AnalysisJob:
    """What every motion of an analysis batch shares: the results, the digest of the model
    (``shared``), ingestion's and reconstruction's runs, the inverse dynamics' options."""

    layout: Layout
    shared: str
    ingested: Mapping[str, MotionRun]
    reconstructed: Mapping[str, MotionRun]
    options: DynamicsOptions
    timeout_s: float | None
    log: logging.Logger

    def fingerprint(self, motion_id: str) -> str:
        """The manifest's capture digest, the checksums of the sensor frames ingestion wrote
        and of what reconstruction wrote, and the options."""
        manifest = read_manifest(self.layout.manifest(motion_id))
        sensors = self.layout.motion_table(motion_id, "sensor_frames").name
        return fingerprint(STAGE, self.shared, manifest.capture_digest(),
                           self.ingested[motion_id].outputs.get(sensors),
                           self.reconstructed[motion_id].outputs, self.options)

    def run(self, motion_id: str) -> str:
        """Analyse one motion; write its tables and status; its status."""
        layout = self.layout
        manifest = read_manifest(layout.manifest(motion_id))
        reconstructed = read_status(layout.status(motion_id, "reconstruct"))
        roots = public_roots(layout, manifest.raw_root)

        def work():
            return analyse(manifest, {name: pq.read_table(layout.motion_table(motion_id, name))
                                      for name in READS}, dynamics_options=self.options)

        if reconstructed.status != "ok":
            done, status = None, StageStatus(motion_id, STAGE, "skipped",
                                             f"reconstruction {reconstructed.status}")
        else:
            done, status = guarded(motion_id, STAGE, work, self.log, timeout_s=self.timeout_s,
                                   roots=roots)
        produced, results = done or ({name: tables.empty(name) for name in ANALYSIS_TABLES}, [])
        for name in ANALYSIS_TABLES:
            tables.write_table(layout.motion_table(motion_id, name), produced[name])
        write_status(layout.status(motion_id, STAGE), status)
        for result in results:
            phases = [p for p in result.phases if p.kind == "double_support"]
            self.log.info("motion %s subject %s: %d support phases (%d double support), "
                          "%d contact frames", motion_id, result.subject_id, len(result.phases),
                          len(phases), int(result.contacts.in_contact.sum()))
        if status.status != "ok":
            self.log.error("motion %s: analysis %s: %s", motion_id, status.status, status.error)
        return status.status

    def batch(self, motion_ids: Sequence[str]) -> BatchOutcome:
        """Analyse the motions whose reconstruction changed."""
        return run_batch(self.layout, STAGE, motion_ids, self.fingerprint, self.run, self.log)
