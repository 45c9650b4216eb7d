"""Snakemake entry point: the subjects' session calibrations (motiondb.jobs.calibrate)."""

from _helpers import configure_logging

from motiondb.jobs.batches import digest_files, read_records
from motiondb.jobs.calibrate import CalibrateJob
from motiondb.layout import Layout

log = configure_logging(snakemake)  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
job = CalibrateJob(Layout(snakemake.config["results"]), params.reconstruction.calibrate,  # noqa: F821
                   params.options, params.reconstruction.ik,
                   digest_files([inputs.model, *inputs.marker_sets]),
                   read_records(inputs.ingest), params.timeout_s, log)
runs = job.run()
log.info("calibrate: %d sessions, %d failed", len(runs), sum(r.status != "ok" for r in runs))
