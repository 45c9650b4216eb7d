"""Snakemake entry point: reconstruct one motion (subjects by IK, objects as 6-D poses)."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from _logging import configure_logging

from motiondb import tables
from motiondb.ik import IKOptions
from motiondb.mmmxml import write_mmm
from motiondb.reconstruct import RECONSTRUCTION_TABLES, reconstruct_from_raw

log = configure_logging(snakemake)  # noqa: F821
inputs, output, params = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
ik = params.ik
options = IKOptions(solver=ik["solver"], joint_set=ik["joint_set"], weights=ik["marker_weights"])
summary = json.loads(Path(inputs.summary).read_text())
produced, motions, fits = reconstruct_from_raw(
    params.raw, summary, pq.read_table(inputs.markers), options, ik["calibrate"],
    ik["object_max_gap_s"], pq.read_table(inputs.sensor_frames),
)
for name in RECONSTRUCTION_TABLES:
    tables.write_table(output[name], produced[name])
write_mmm(output.mmm, motions)
for fit in fits:
    fitted = fit.fit.fitted
    error_mm = 1e3 * np.nanmean(fit.fit.mean_error_m) if fitted.any() else float("nan")
    log.info("motion %s subject %s: %d/%d frames fitted, mean marker error %.1f mm, %.0f frames/s",
             summary["motion_id"], fit.subject_id, fitted.sum(), fitted.size, error_mm,
             fitted.size / max(fit.seconds, 1e-9))
