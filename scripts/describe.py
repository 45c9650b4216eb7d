"""Snakemake entry point: the descriptions of a batch of motions (motiondb.jobs.describe)."""

from pathlib import Path

from _helpers import configure_logging

from motiondb.jobs.describe import describe_batch, write_descriptions
from motiondb.layout import Layout
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
found = describe_batch(Path(params.raw), Layout(snakemake.config["results"]),  # noqa: F821
                       params.motions, load_tree(inputs.taxonomy), log)
write_descriptions(snakemake.output[0], snakemake.wildcards.batch, found)  # noqa: F821
