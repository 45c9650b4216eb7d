"""Snakemake entry point: CoM, angular momentum, support contacts and poses of one motion."""

import pyarrow.parquet as pq
from _helpers import configure_logging, motion_stage

from motiondb.analysis.analyse import ANALYSIS_TABLES, analyse
from motiondb.db import tables
from motiondb.manifest import read_manifest
from motiondb.stage import StageStatus, read_status, write_status

log = configure_logging(snakemake)  # noqa: F821
inputs, output = snakemake.input, snakemake.output  # noqa: F821
manifest = read_manifest(inputs.manifest)
motion_id = manifest.motion_id
reconstructed = read_status(inputs.reconstruct_status)


def work():
    reconstruction = {
        name: pq.read_table(inputs[name])
        for name in ("root_poses", "joint_angles", "object_poses", "subject_calibration")
    }
    return analyse(manifest, reconstruction)


if reconstructed.status != "ok":
    done, status = None, StageStatus(motion_id, "analysis", "skipped",
                                     f"reconstruction {reconstructed.status}")
else:
    done, status = motion_stage(snakemake, "analysis", work, log,  # noqa: F821
                                raw_root=manifest.raw_root)
produced, results = done or ({name: tables.empty(name) for name in ANALYSIS_TABLES}, [])
for name in ANALYSIS_TABLES:
    tables.write_table(output[name], produced[name])
write_status(output.status, status)
for result in results:
    phases = [p for p in result.phases if p.kind == "double_support"]
    log.info("motion %s subject %s: %d support phases (%d double support), %d contact frames",
             motion_id, result.subject_id, len(result.phases), len(phases),
             int(result.contacts.in_contact.sum()))
if status.status != "ok":
    log.error("motion %s: analysis %s: %s", motion_id, status.status, status.error)
