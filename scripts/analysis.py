"""Snakemake entry point: analyse a batch of motions (motiondb.jobs.analysis)."""

from _helpers import configure_logging

from motiondb.jobs.analysis import STAGE, AnalysisJob
from motiondb.jobs.batches import digest_files, read_record, write_record
from motiondb.layout import Layout

log = configure_logging(snakemake)  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
job = AnalysisJob(Layout(snakemake.config["results"]), digest_files([inputs.model]),  # noqa: F821
                  read_record(inputs.ingest), read_record(inputs.reconstruct), params.options,
                  params.timeout_s, log)
outcome = job.batch(params.motions)
write_record(snakemake.output[0], STAGE, snakemake.wildcards.batch, outcome.runs)  # noqa: F821
