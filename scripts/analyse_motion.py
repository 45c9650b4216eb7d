"""Snakemake entry point: CoM, angular momentum, support contacts and poses of one motion."""

import json
from pathlib import Path

import pyarrow.parquet as pq
from _logging import configure_logging

from motiondb import tables
from motiondb.analysis_tables import ANALYSIS_TABLES, analyse_from_raw
from motiondb.errors import MotionDBError

log = configure_logging(snakemake)  # noqa: F821
inputs, output, params = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
summary = json.loads(Path(inputs.summary).read_text())
reconstruction = {
    name: pq.read_table(inputs[name])
    for name in ("root_poses", "joint_angles", "object_poses", "subject_calibration")
}
try:
    produced, results = analyse_from_raw(params.raw, summary, reconstruction)
except MotionDBError as exc:  # this motion's tables stay empty; the others are unaffected
    log.error("motion %s: analysis failed: %s", summary["motion_id"], exc)
    produced, results = {name: tables.empty(name) for name in ANALYSIS_TABLES}, []
for name in ANALYSIS_TABLES:
    tables.write_table(output[name], produced[name])
for result in results:
    phases = [p for p in result.phases if p.kind == "double_support"]
    log.info("motion %s subject %s: %d support phases (%d double support), %d contact frames",
             summary["motion_id"], result.subject_id, len(result.phases), len(phases),
             int(result.contacts.in_contact.sum()))
