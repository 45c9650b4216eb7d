"""Snakemake entry point: dataset-wide tables and the run report (every failure, by stage)."""

import csv
import io
import json

from _helpers import configure_logging

from motiondb.db import tables
from motiondb.db.catalog import build_tables
from motiondb.files import write_atomic
from motiondb.layout import PER_MOTION_TABLES, STAGES, TABLES
from motiondb.raw.loader import load_dataset_info
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
inputs, params, output = snakemake.input, snakemake.params, snakemake.output  # noqa: F821
n = len(inputs.manifests)
per_motion = {name: inputs.per_motion[i * n : (i + 1) * n]
              for i, name in enumerate(PER_MOTION_TABLES)}
statuses = {stage: inputs.statuses[i * n : (i + 1) * n] for i, stage in enumerate(STAGES[1:])}
results_root = snakemake.config["results"]  # noqa: F821
built, failures = build_tables(params.raw, results_root, load_dataset_info(params.raw),
                               inputs.manifests, statuses, per_motion, load_tree(inputs.taxonomy))
for name, path in zip(TABLES, output.tables, strict=True):
    tables.write_table(path, built[name])
motions = built["motions"].to_pylist()
report = {
    "motions": len(motions),
    "ok": sum(m["status"] == "ok" for m in motions),
    "failed": [f for f in failures if f["motion_id"]],
    "metadata_problems": [f["error"] for f in failures if not f["motion_id"]],
    "rows": {name: built[name].num_rows for name in TABLES},
}
write_atomic(output.report, json.dumps(report, indent=1) + "\n")
buffer = io.StringIO()
writer = csv.writer(buffer, lineterminator="\n")
writer.writerow(["motion_id", "stage", "error"])
writer.writerows([f["motion_id"] or "", f["stage"], f["error"]] for f in failures)
write_atomic(output.failures, buffer.getvalue())
log.info("tables: %d motions, %d ok, %d failed", n, report["ok"], len(report["failed"]))
for failure in failures:
    log.error("FAILED %s [%s]: %s", failure["motion_id"] or "metadata", failure["stage"],
              failure["error"])
