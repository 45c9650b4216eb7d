$schema: "https://json-schema.org/draft/2020-12/schema"
title: MotionDB workflow configuration
type: object
additionalProperties: false
properties:
  raw:
    type: string
    description: raw dataset folder; empty for the bundled synthetic sample dataset
  results:
    type: string
    minLength: 1
    description: folder that receives every output of the workflow
  model:
    type: object
    additionalProperties: false
    properties:
      height_m: {type: number, minimum: 0.3, maximum: 3.0, description: "reference subject height, m"}
      mass_kg: {type: number, minimum: 1, maximum: 500, description: "reference subject mass, kg"}
      marker_set: {type: string, description: "marker set exported with the model"}
  ik:
    type: object
    additionalProperties: false
    properties:
      solver: {enum: [lm, subplex], description: "inverse kinematics solver"}
      joint_set: {type: string, description: "joint set fitted besides the root"}
      calibrate: {type: boolean, description: "calibrate each subject's model once per capture session"}
      object_max_gap_s: {type: number, minimum: 0, description: "object pose gaps up to this long (s) are interpolated"}
      marker_weights:
        type: object
        additionalProperties: {type: number, exclusiveMinimum: 0}
        description: "per-marker weights of the IK objective (default 1)"
  calibration:
    type: object
    additionalProperties: false
    properties:
      motions: {type: integer, minimum: 1, description: "motions of a session a calibration is fitted on"}
      frames: {type: integer, minimum: 1, description: "calibration frames"}
      refit_on_new_motions: {type: boolean, description: "fit again when a session gains or loses a motion"}
  analysis:
    type: object
    additionalProperties: false
    properties:
      dynamics_window_s: {type: number, exclusiveMinimum: 0, description: "quartic Savitzky-Golay window of the inverse dynamics' q̇ and q̈, s"}
  video:
    type: object
    additionalProperties: false
    properties:
      max_size_px: {type: integer, minimum: 16, description: "longest side of the web transcode, px"}
      thumbnails: {type: integer, minimum: 1, maximum: 64, description: "frames in the thumbnail strip"}
      detect_short_sides_px:
        type: array
        items: {type: integer, minimum: 64}
        minItems: 1
        description: "short sides of the frames the face detector sees (one pass each), px"
      detect_every: {type: integer, minimum: 1, description: "run the face detector on every n-th frame"}
      follow_frames: {type: integer, minimum: 0, description: "frames a face is followed before / after a detection"}
      face_model: {type: string, description: "CenterFace ONNX file; empty: the one of the installed deface package"}
  limits:
    type: object
    additionalProperties: false
    properties:
      stage_timeout_s: {type: number, minimum: 0, description: "time limit of one motion's stage (ingest, reconstruct, analysis, video), s; past it the stage is that motion's failure; 0: none"}
  jobs:
    type: object
    additionalProperties: false
    properties:
      batches: {type: integer, minimum: 1, maximum: 100000, description: "number of batches the motions are split into; each per-motion stage runs as one job per batch"}
  release:
    type: object
    additionalProperties: false
    properties:
      part_max_mb: {type: number, exclusiveMinimum: 0, description: "size cap of each data archive, MB (10^6 bytes)"}
      date: {type: string, pattern: '^(\d{4}-\d{2}-\d{2})?$', description: "release date YYYY-MM-DD; empty: the day of SOURCE_DATE_EPOCH, else of the build (UTC)"}
required: [raw, results, model, ik]
