"""Snakemake entry point: anonymised web videos, posters and thumbnails of one motion."""

from dataclasses import replace
from pathlib import Path

import cv2
from _helpers import configure_logging, motion_stage, public_roots

from motiondb.db import tables
from motiondb.errors import MotionDBError
from motiondb.files import sha256
from motiondb.layout import Layout
from motiondb.manifest import read_manifest
from motiondb.media import anonymise
from motiondb.media.publish import motion_videos, video_status
from motiondb.stage import StageStatus, public_message, write_status

log = configure_logging(snakemake)  # noqa: F821
inputs, output, params = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
cv2.setNumThreads(1)
options = params.options  # motiondb.options.Video
manifest = read_manifest(inputs.manifest)
motion_id = manifest.motion_id
layout = Layout(snakemake.config["results"])  # noqa: F821


def work():
    try:
        detector = anonymise.FaceDetector(anonymise.find_model(options.face_model or None),
                                          options.anonymise)
    except MotionDBError as exc:  # no video of this motion is published; the workflow goes on
        detector = anonymise.DetectorUnavailable(str(exc))
    Path(output.folder).mkdir(parents=True, exist_ok=True)
    return motion_videos(manifest, output.folder, detector, options.web)


if not manifest.ok:
    rows, status = [], StageStatus(motion_id, "video", "skipped", "ingestion failed")
    Path(output.folder).mkdir(parents=True, exist_ok=True)
else:
    rows, status = motion_stage(snakemake, "video", work, log,  # noqa: F821
                                raw_root=manifest.raw_root)
    Path(output.folder).mkdir(parents=True, exist_ok=True)
    roots = public_roots(snakemake, manifest.raw_root)  # noqa: F821
    for row in rows or []:
        row["error"] = row.get("error") and public_message(row["error"], roots)
    status = video_status(motion_id, rows) if rows is not None else status
columns = {f.name: [r.get(f.name) for r in rows or []] for f in tables.TABLES["videos"].schema}
tables.write_table(output.table, tables.to_arrow("videos", columns))
# unblurred transcodes are withheld, unless identical to their published version (no face)
published = {r["sha256"] for r in rows or [] if r.get("path")}
internal = sorted(p for p in (Path(output.folder) / "internal").rglob("*") if p.is_file())
withheld = tuple(
    {"path": layout.public(p), "sha256": digest}
    for p in internal if (digest := sha256(p)) not in published
)
write_status(output.status, replace(status, withheld=withheld))
for row in rows or []:
    if row["status"] == "ok":
        log.info("motion %s video %s: %d frames, faces in %d of %d analysed, %d blurred",
                 row["motion_id"], row["video"], row["frames"], row["frames_with_faces"],
                 row["frames_analysed"], row["frames_blurred"])
    else:
        log.error("motion %s video %s: FAILED: %s", row["motion_id"], row["video"], row["error"])
