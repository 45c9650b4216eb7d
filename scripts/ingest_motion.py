"""Snakemake entry point: ingest one motion into its manifest and per-motion tables."""

from dataclasses import replace

from _helpers import configure_logging, motion_stage, public_roots

from motiondb.db import tables
from motiondb.errors import DatasetError
from motiondb.manifest import write_manifest
from motiondb.raw import markersets
from motiondb.raw.ingest import PER_MOTION_TABLES, failed_ingest, ingest_motion
from motiondb.raw.loader import load_object, load_subject
from motiondb.stage import public_message
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
motion_id = snakemake.wildcards.motion  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
root = params.raw


def work():
    documents = markersets.dataset_documents(root)
    return ingest_motion(
        root,
        motion_id,
        resolve_tag=load_tree(inputs.taxonomy).resolve,
        marker_sets=markersets.labels(documents),
        documents={k: v for k, v in documents.items() if not isinstance(v, DatasetError)},
        object_model=lambda object_id: load_object(root, object_id),
        subject=lambda subject_id: load_subject(root, subject_id),
    )


result, status = motion_stage(snakemake, "ingest", work, log)  # noqa: F821
result = result or failed_ingest(motion_id, status.error)
for name in PER_MOTION_TABLES:
    tables.write_table(snakemake.output[name], result.tables[name])  # noqa: F821
manifest = result.manifest
roots = public_roots(snakemake)  # noqa: F821
manifest = replace(manifest, error=manifest.error and public_message(manifest.error, roots),
                   warnings=tuple(public_message(w, roots) for w in manifest.warnings))
write_manifest(snakemake.output.manifest, manifest)  # noqa: F821
for warning in manifest.warnings:
    log.warning("motion %s: %s", motion_id, warning)
if manifest.ok:
    log.info("motion %s: ok, %d frames at %.0f Hz, %d warnings", motion_id, manifest.n_frames,
             manifest.rate_hz, len(manifest.warnings))
else:
    log.error("motion %s: FAILED: %s", motion_id, manifest.error)
