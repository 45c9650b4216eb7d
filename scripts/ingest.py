"""Snakemake entry point: ingest a batch of motions (motiondb.jobs.ingest)."""

from pathlib import Path

from _helpers import configure_logging

from motiondb.jobs.batches import digest_files, write_record
from motiondb.jobs.ingest import STAGE, IngestJob
from motiondb.layout import Layout

log = configure_logging(snakemake)  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
job = IngestJob(Path(params.raw), Layout(snakemake.config["results"]),  # noqa: F821
                digest_files([*inputs.schemas, *inputs.marker_sets]), params.timeout_s, log)
outcome = job.batch(params.motions)
write_record(snakemake.output[0], STAGE, snakemake.wildcards.batch, outcome.runs)  # noqa: F821
