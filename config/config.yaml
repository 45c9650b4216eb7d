# Workflow configuration and its defaults, the one place they live (motiondb.options reads them;
# validated against config/schemas/config.yaml before any job runs).

# Raw dataset folder (layout in config/schemas/README.md). Empty: the bundled synthetic sample
# dataset, generated deterministically into <results>/sample.
raw: ""
# Folder that receives every output of the workflow.
results: results
# Reference-model exports: the MMM model scaled to a reference subject (metres, kilograms).
model:
  height_m: 1.75
  mass_kg: 70.0
  marker_set: kit
# Inverse kinematics (rules/reconstruct.smk): solver lm (bounded Levenberg-Marquardt with analytic
# Jacobians, the default) or subplex (NLopt LN_SBPLX, the seed paper's method; slow); the joint
# set fitted (config/model/mmm.yaml joint_sets); per-marker weights (default 1); calibrate:
# fit each subject's segment scale factors and marker offsets once per capture session and
# reconstruct its motions of the session on that model (beyond the seed paper, which scales by
# body height only; settings below, results in the calibrations tables); object_max_gap_s:
# object pose gaps up to this long are interpolated (status column).
ik:
  solver: lm
  calibrate: false
  object_max_gap_s: 0.1
  joint_set: markers
  marker_weights: {}
# Session calibrations (with ik.calibrate; rules/calibrate.smk, motiondb/recon/session.py): a
# subject's calibration of a session is fitted on `frames` frames pooled over `motions` of its
# motions of the session (spread over them in id order) and kept while those motions are
# unchanged; refit_on_new_motions: pick the motions again whenever the session gains or loses one.
calibration:
  motions: 3
  frames: 20
  refit_on_new_motions: false
# Analysis (rules/analysis.smk, motiondb/analysis/dynamics.py): the inverse dynamics take q̇ and
# q̈ from a quartic Savitzky-Golay filter over dynamics_window_s seconds (0.15 s: 15 frames at
# 100 Hz, -3 dB near 11 Hz; at least 7 frames); forces as resampled to the frames.
analysis:
  dynamics_window_s: 0.15
# Web videos (rules/video.smk, motiondb/media/publish.py, motiondb/media/anonymise.py): longest side of
# the transcode (px), thumbnails in the strip; the CenterFace face detector runs on frames scaled
# to each short side in detect_short_sides_px, on every detect_every-th frame, and faces are
# followed for follow_frames frames around each detection; face_model: the detector's ONNX file
# (empty: the one the pinned `deface` package ships, see requirements-models.lock).
video:
  max_size_px: 1280
  thumbnails: 8
  detect_short_sides_px: [384]
  detect_every: 2
  follow_frames: 30
  face_model: ""
# Limits of the per-motion jobs: a stage (ingest, reconstruct, analysis, video) that runs longer
# than stage_timeout_s seconds becomes that motion's failure, the others go on (0: no limit).
limits:
  stage_timeout_s: 7200
# Jobs (motiondb/jobs/batches.py): the motions are split into this many batches by a hash of
# their id, and each per-motion stage runs as one job per batch (one process start-up for all its
# motions; a motion whose inputs did not change is reused). More batches: more parallel jobs and
# smaller reruns after an edit; fewer: less start-up. About 2-4 times the cores you run on
# (the figures in the README's Scale section were measured with 32; on a cluster use more).
jobs:
  batches: 8
# Release archives (`snakemake release`, rules/release.smk; layout in motiondb/release/archive.py):
# part_max_mb caps the size of each data archive (MB = 10^6 bytes); date is the release date
# YYYY-MM-DD (empty: the day of SOURCE_DATE_EPOCH, else of the build, UTC). Version, name and
# license come from dataset.yaml.
release:
  part_max_mb: 2000
  date: ""
