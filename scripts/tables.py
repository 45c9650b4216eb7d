"""Snakemake entry point: the dataset tables made from metadata, and the run report (every
failure, by stage). The partitioned tables are the table_parts jobs'."""

import csv
import io
import json

import pyarrow as pa
import pyarrow.parquet as pq
from _helpers import configure_logging

from motiondb.db import tables
from motiondb.db.catalog import build_tables
from motiondb.files import write_atomic
from motiondb.jobs.batches import read_records
from motiondb.jobs.calibrate import calibration_tables, read_calibration_records
from motiondb.jobs.describe import read_descriptions
from motiondb.jobs.tables import (
    read_known_rows,
    read_unreadable,
    remove_stale_parts,
    write_known,
)
from motiondb.layout import FILE_TABLES, STAGES, Layout
from motiondb.raw.loader import load_dataset_info
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
inputs, params, output = snakemake.input, snakemake.params, snakemake.output  # noqa: F821
layout = Layout(snakemake.config["results"])  # noqa: F821
runs = {stage: read_records(inputs[stage]) for stage in STAGES}
fit_summary = pa.concat_tables([pq.ParquetFile(p).read() for p in inputs.fit_summary]) \
    if inputs.fit_summary else tables.empty("fit_summary")
known = read_known_rows(layout)
paths = dict(zip(FILE_TABLES, output.tables, strict=True))
built, failures, keys = build_tables(
    params.raw, layout.root, load_dataset_info(params.raw), runs,
    read_descriptions(inputs.descriptions), read_unreadable(inputs.part_records), fit_summary,
    load_tree(inputs.taxonomy), paths, known)  # writes the tables made motion by motion
reused = sum(known.keys.get(m) == k for m, k in keys.items())
log.info("tables: rows of %d motions reused, %d made again", reused, len(keys) - reused)
built |= calibration_tables(layout, read_calibration_records(inputs.calibrations))
for name, table in built.items():
    tables.write_table(paths[name], table)
write_known(layout, keys)  # after the tables: a key never vouches for rows not written
for path in remove_stale_parts(layout, params.batches):
    log.info("removed the part of a batch no longer planned: %s", path)
status = pq.read_table(paths["motions"], columns=["status"])["status"]
report = {
    "motions": len(status),
    "ok": status.to_pylist().count("ok"),
    "failed": [f for f in failures if f["motion_id"]],
    "metadata_problems": [f["error"] for f in failures if not f["motion_id"]],
    "rows": {name: pq.ParquetFile(paths[name]).metadata.num_rows for name in FILE_TABLES},
}
write_atomic(output.report, json.dumps(report, indent=1) + "\n")
buffer = io.StringIO()
writer = csv.writer(buffer, lineterminator="\n")
writer.writerow(["motion_id", "stage", "error"])
writer.writerows([f["motion_id"] or "", f["stage"], f["error"]] for f in failures)
write_atomic(output.failures, buffer.getvalue())
log.info("tables: %d motions, %d ok, %d failed", report["motions"], report["ok"],
         len(report["failed"]))
for failure in failures:
    log.error("FAILED %s [%s]: %s", failure["motion_id"] or "metadata", failure["stage"],
              failure["error"])
