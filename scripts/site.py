"""Snakemake entry point: build the static website from the tables, the index and per-motion
results."""

from pathlib import Path

from _helpers import configure_logging

from motiondb.jobs.batches import read_records
from motiondb.layout import SITE_STAGES
from motiondb.privacy import load_gate
from motiondb.web.site import build_site

log = configure_logging(snakemake)  # noqa: F821
params, inputs, output = snakemake.params, snakemake.input, snakemake.output  # noqa: F821
site = Path(output.index).parent  # <results>/site/index.html
runs = {stage: read_records(inputs[stage]) for stage in SITE_STAGES}  # the batch records
report = build_site(site.parent, site, index=Path(inputs.index),
                    gate=load_gate(params.private, inputs.privacy), runs=runs)
log.info("site: %d files written, %d made but unchanged, %d kept (inputs unchanged), %d removed",
         len(report.written), len(report.unchanged), report.skipped, len(report.removed))
for motion_id, error in report.failed:
    log.error("FAILED motion page %s: %s", motion_id, error)
