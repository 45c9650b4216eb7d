"""Snakemake entry point: reconstruct one motion (subjects by IK, objects as 6-D poses)."""

import numpy as np
import pyarrow.parquet as pq
from _helpers import configure_logging, motion_stage

from motiondb.db import tables
from motiondb.formats.mmm import write_mmm
from motiondb.manifest import read_manifest
from motiondb.recon.reconstruct import RECONSTRUCTION_TABLES, fit_problems, reconstruct_motion
from motiondb.stage import StageStatus, write_status

log = configure_logging(snakemake)  # noqa: F821
inputs, output, params = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
options = params.options  # motiondb.options.Reconstruction
manifest = read_manifest(inputs.manifest)
motion_id = manifest.motion_id


def work():
    produced, motions, fits = reconstruct_motion(
        manifest, pq.read_table(inputs.markers), options.ik, options.calibrate,
        options.object_max_gap_s, pq.read_table(inputs.sensor_frames),
    )
    write_mmm(output.mmm, motions)
    return produced, fits


if not manifest.ok:
    done, status = None, StageStatus(motion_id, "reconstruct", "skipped", "ingestion failed")
else:
    done, status = motion_stage(snakemake, "reconstruct", work, log,  # noqa: F821
                                raw_root=manifest.raw_root)
produced, fits = done or ({name: tables.empty(name) for name in RECONSTRUCTION_TABLES}, [])
if done is None:
    write_mmm(output.mmm, [])
elif problems := fit_problems(fits):
    status = StageStatus(motion_id, "reconstruct", "failed", "; ".join(problems))
for name in RECONSTRUCTION_TABLES:
    tables.write_table(output[name], produced[name])
write_status(output.status, status)
for fit in fits:
    fitted = fit.fit.fitted
    error_mm = 1e3 * np.nanmean(fit.fit.mean_error_m) if fitted.any() else float("nan")
    log.info("motion %s subject %s: %d/%d frames fitted, mean marker error %.1f mm, %.0f frames/s",
             motion_id, fit.subject_id, fitted.sum(), fitted.size, error_mm,
             fitted.size / max(fit.seconds, 1e-9))
if status.status != "ok":
    log.error("motion %s: reconstruction %s: %s", motion_id, status.status, status.error)
