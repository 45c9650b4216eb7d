"""Snakemake entry point: a batch's parts of the partitioned tables (motiondb.jobs.tables)."""

from pathlib import Path

from _helpers import configure_logging

from motiondb.jobs.batches import read_records
from motiondb.jobs.tables import write_parts
from motiondb.layout import STAGES, Layout

log = configure_logging(snakemake)  # noqa: F821
params, output = snakemake.params, snakemake.output  # noqa: F821
batch = snakemake.wildcards.batch  # noqa: F821
runs = {stage: read_records([snakemake.input[stage]]) for stage in STAGES}  # noqa: F821
unreadable, reused = write_parts(Layout(snakemake.config["results"]), batch,  # noqa: F821
                                 params.motions, Path(output.record), runs)
log.info("table parts %s: %d motions (rows of %d from the last parts), %d unreadable", batch,
         len(params.motions), reused, len(unreadable))
for entry in unreadable:
    log.error("motion %s: %s", entry["motion_id"], entry["error"])
