"""Snakemake entry point: reconstruct a batch of motions (motiondb.jobs.reconstruct)."""

from _helpers import configure_logging

from motiondb.jobs.batches import digest_files, read_record, write_record
from motiondb.jobs.calibrate import read_calibration_records
from motiondb.jobs.reconstruct import STAGE, ReconstructJob
from motiondb.layout import Layout

log = configure_logging(snakemake)  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
job = ReconstructJob(Layout(snakemake.config["results"]), params.options,  # noqa: F821
                     digest_files([inputs.model, *inputs.marker_sets]),
                     read_record(inputs.ingest), params.timeout_s, log,
                     read_calibration_records(inputs.calibrations))
outcome = job.batch(params.motions)
write_record(snakemake.output[0], STAGE, snakemake.wildcards.batch, outcome.runs)  # noqa: F821
