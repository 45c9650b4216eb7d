"""Snakemake entry point: write the bundled synthetic sample dataset."""

from _helpers import configure_logging

from motiondb.sample.writer import write_sample

log = configure_logging(snakemake)  # noqa: F821
ids = write_sample(snakemake.output[0])  # noqa: F821
log.info("sample dataset: %d motions in %s", len(ids), snakemake.output[0])  # noqa: F821
