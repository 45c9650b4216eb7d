"""Snakemake entry point: ingest one motion into its per-motion tables and summary."""

import json

from _helpers import configure_logging, motion_stage, public_roots

from motiondb.body.markersets import dataset_marker_sets
from motiondb.body.model import load_marker_sets
from motiondb.db import tables
from motiondb.files import write_atomic
from motiondb.raw.ingest import PER_MOTION_TABLES, failed_ingest, ingest_motion
from motiondb.raw.loader import load_object, load_subject
from motiondb.raw.messages import DatasetError
from motiondb.stage import public_message
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
motion_id = snakemake.wildcards.motion  # noqa: F821
params = snakemake.params  # noqa: F821
root = params.raw


def work():
    return ingest_motion(
        root,
        motion_id,
        resolve_tag=load_tree().resolve,
        marker_sets={name: s.labels for name, s in load_marker_sets().items()} | {
            name: found if isinstance(found, DatasetError) else found.labels
            for name, found in dataset_marker_sets(root).items()},
        object_model=lambda object_id: load_object(root, object_id),
        subject=lambda subject_id: load_subject(root, subject_id),
    )


result, status = motion_stage(snakemake, "ingest", work, log)  # noqa: F821
result = result or failed_ingest(motion_id, status.error)
for name in PER_MOTION_TABLES:
    tables.write_table(snakemake.output[name], result.tables[name])  # noqa: F821
summary = result.summary()
roots = public_roots(snakemake)  # noqa: F821
summary["error"] = summary["error"] and public_message(summary["error"], roots)
summary["warnings"] = [public_message(w, roots) for w in summary["warnings"]]
write_atomic(snakemake.output.summary, json.dumps(summary, indent=1) + "\n")  # noqa: F821
for warning in result.warnings:
    log.warning("motion %s: %s", motion_id, warning)
if result.status == "ok":
    log.info("motion %s: ok, %d frames at %.0f Hz, %d warnings", motion_id, result.n_frames,
             result.rate_hz, len(result.warnings))
else:
    log.error("motion %s: FAILED: %s", motion_id, result.error)
