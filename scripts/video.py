"""Snakemake entry point: web videos of a batch of motions (motiondb.jobs.video)."""

import cv2
from _helpers import configure_logging

from motiondb.jobs.batches import write_record
from motiondb.jobs.video import STAGE, VideoJob
from motiondb.layout import Layout

log = configure_logging(snakemake)  # noqa: F821
params = snakemake.params  # noqa: F821
cv2.setNumThreads(1)  # the workflow runs jobs side by side
job = VideoJob(Layout(snakemake.config["results"]), params.options, params.timeout_s, log)  # noqa: F821
outcome = job.batch(params.motions)
write_record(snakemake.output[0], STAGE, snakemake.wildcards.batch, outcome.runs)  # noqa: F821
