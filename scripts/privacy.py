"""Snakemake entry point: the privacy gate on the dataset tables (fails the job on a finding)."""

import json

from _helpers import configure_logging

from motiondb import privacy
from motiondb.files import write_atomic
from motiondb.jobs.batches import read_records
from motiondb.layout import Layout

log = configure_logging(snakemake)  # noqa: F821
inputs, params, output = snakemake.input, snakemake.params, snakemake.output  # noqa: F821
layout = Layout(snakemake.config["results"])  # noqa: F821
withheld = {}
for stage in ("ingest", "video"):  # the stages whose outputs withhold files
    for motion_id in read_records(inputs[stage]):
        status = layout.status(motion_id, stage)
        withheld |= privacy.withheld_of(json.loads(status.read_text(encoding="utf-8")))
gate = privacy.Gate(privacy.private_values(params.private), withheld)
findings = privacy.check_tables(gate, privacy.table_files(layout.root / "tables", inputs.tables),
                                state=layout.privacy_state)  # unchanged clean files not reread
for finding in findings:
    log.error("%s", finding)
if findings:  # the index, the site and the release are not built
    raise SystemExit(str(privacy.PrivacyError(findings)))
report = {"format": 1, "private_values": len(gate.values),
          "subjects": len({v.subject for v in gate.values}), "tables": len(inputs.tables),
          "withheld": dict(sorted(withheld.items()))}
write_atomic(output[0], json.dumps(report, indent=1) + "\n")
log.info("privacy gate: %d table files clean of %d private values of %d subjects; %d withheld "
         "files", report["tables"], report["private_values"], report["subjects"], len(withheld))
