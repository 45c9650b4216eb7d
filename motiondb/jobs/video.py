"""Web videos of a batch of motions: anonymised H.264 MP4s, posters and thumbnail strips
(:func:`motiondb.media.publish.motion_videos`)."""

from __future__ import annotations

import logging
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, replace

from motiondb.db import tables
from motiondb.errors import MotionDBError
from motiondb.files import sha256
from motiondb.jobs.batches import BatchOutcome, fingerprint, public_roots, run_batch
from motiondb.layout import Layout
from motiondb.manifest import read_manifest
from motiondb.media import anonymise
from motiondb.media.publish import motion_videos, video_status
from motiondb.options import Video
from motiondb.stage import StageStatus, guarded, public_message, write_status

STAGE = "video"


@dataclass(frozen=True)
class VideoJob:
    """What every motion of a video batch shares: the results and the options."""

    layout: Layout
    options: Video
    timeout_s: float | None
    log: logging.Logger

    def fingerprint(self, motion_id: str) -> str:
        """The manifest's capture digest (the videos' checksums) and the options."""
        manifest = read_manifest(self.layout.manifest(motion_id))
        return fingerprint(STAGE, self.options, manifest.capture_digest())

    def run(self, motion_id: str) -> str:
        """Publish one motion's videos; write its table and status; its status."""
        layout, options = self.layout, self.options
        manifest = read_manifest(layout.manifest(motion_id))
        folder = layout.videos(motion_id)
        shutil.rmtree(folder, ignore_errors=True)  # no file of an earlier run stays
        folder.mkdir(parents=True)
        roots = public_roots(layout, manifest.raw_root)

        def work():
            try:
                detector = anonymise.FaceDetector(
                    anonymise.find_model(options.face_model or None), options.anonymise)
            except MotionDBError as exc:  # no video of this motion is published; others go on
                detector = anonymise.DetectorUnavailable(str(exc))
            return motion_videos(manifest, str(folder), detector, options.web)

        if not manifest.ok:
            rows, status = [], StageStatus(motion_id, STAGE, "skipped", "ingestion failed")
        else:
            rows, status = guarded(motion_id, STAGE, work, self.log, timeout_s=self.timeout_s,
                                   roots=roots)
            for row in rows or []:
                row["error"] = row.get("error") and public_message(row["error"], roots)
            status = video_status(motion_id, rows) if rows is not None else status
        columns = {f.name: [r.get(f.name) for r in rows or []]
                   for f in tables.TABLES["videos"].schema}
        tables.write_table(layout.motion_table(motion_id, "videos"),
                           tables.to_arrow("videos", columns))
        # unblurred transcodes are withheld, unless identical to their published version
        published = {r["sha256"] for r in rows or [] if r.get("path")}
        internal = sorted(p for p in (folder / "internal").rglob("*") if p.is_file())
        withheld = tuple({"path": layout.public(p), "sha256": digest}
                         for p in internal if (digest := sha256(p)) not in published)
        write_status(layout.status(motion_id, STAGE), replace(status, withheld=withheld))
        for row in rows or []:
            if row["status"] == "ok":
                self.log.info("motion %s video %s: %d frames, faces in %d of %d analysed, "
                              "%d blurred", row["motion_id"], row["video"], row["frames"],
                              row["frames_with_faces"], row["frames_analysed"],
                              row["frames_blurred"])
            else:
                self.log.error("motion %s video %s: FAILED: %s", row["motion_id"], row["video"],
                               row["error"])
        return status.status

    def batch(self, motion_ids: Sequence[str]) -> BatchOutcome:
        """Publish the videos of the motions whose videos or options changed."""
        return run_batch(self.layout, STAGE, motion_ids, self.fingerprint, self.run, self.log)

