"""Snakemake entry point: anonymised web videos, posters and thumbnails of one motion."""

import json
from pathlib import Path

import cv2
from _logging import configure_logging

from motiondb import anonymise, tables
from motiondb.errors import MotionDBError
from motiondb.webvideo import WebSettings, motion_videos

log = configure_logging(snakemake)  # noqa: F821
inputs, output, params = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
cv2.setNumThreads(1)
options = dict(params.video)
web = WebSettings(**{k: options.pop(k) for k in ("max_size_px", "thumbnails") if k in options})
face_model = options.pop("face_model", "") or None
if "detect_short_sides_px" in options:  # a YAML list; Settings holds a tuple
    options["detect_short_sides_px"] = tuple(options["detect_short_sides_px"])
summary = json.loads(Path(inputs.summary).read_text())
try:
    detector = anonymise.FaceDetector(anonymise.find_model(face_model),
                                      anonymise.Settings(**options))
except MotionDBError as exc:  # no video of this motion is published; the workflow goes on
    detector = anonymise.DetectorUnavailable(str(exc))
Path(output.folder).mkdir(parents=True, exist_ok=True)
rows = motion_videos(params.raw, summary, output.folder, detector, web)
columns = {f.name: [r.get(f.name) for r in rows] for f in tables.TABLES["videos"].schema}
tables.write_table(output.table, tables.to_arrow("videos", columns))
for row in rows:
    if row["status"] == "ok":
        log.info("motion %s video %s: %d frames, faces in %d of %d analysed, %d blurred",
                 row["motion_id"], row["video"], row["frames"], row["frames_with_faces"],
                 row["frames_analysed"], row["frames_blurred"])
    else:
        log.error("motion %s video %s: FAILED: %s", row["motion_id"], row["video"], row["error"])
