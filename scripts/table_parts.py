"""Snakemake entry point: a batch's parts of the partitioned tables (motiondb.jobs.tables)."""

from pathlib import Path

from _helpers import configure_logging

from motiondb.jobs.tables import write_parts
from motiondb.layout import Layout

log = configure_logging(snakemake)  # noqa: F821
params, output = snakemake.params, snakemake.output  # noqa: F821
batch = snakemake.wildcards.batch  # noqa: F821
unreadable = write_parts(Layout(snakemake.config["results"]), batch, params.motions,  # noqa: F821
                         Path(output.record))
log.info("table parts %s: %d motions, %d unreadable", batch, len(params.motions), len(unreadable))
for entry in unreadable:
    log.error("motion %s: %s", entry["motion_id"], entry["error"])
