# Schema of <root>/markersets/<id>.yaml: a marker set of the raw dataset's own, on the MMM model.
# The id is the file name; motions name it in subjects[].marker_set like MotionDB's own sets
# (config/model/markersets/). Each marker is placed either at an anatomical landmark of the
# model (a marker of the KIT set, e.g. RKNE for the lateral femoral epicondyle), optionally
# shifted, or on a segment at an offset. Offsets and shifts are in the segment's frame (x to the
# subject's right, y forward, z up, in the neutral pose) as fractions of body height, like the
# offsets of config/model/markersets/; `ik.calibrate: true` fits them to each subject.
$schema: https://json-schema.org/draft/2020-12/schema
$id: https://motiondb.invalid/schemas/markerset.yaml
title: MotionDB marker set
type: object
additionalProperties: false
required: [markers]
properties:
  description:
    type: string
    description: a free-text description of the marker set
  markers:
    type: object
    minProperties: 3
    description: marker labels (as in the C3D files, without a subject prefix) mapped to placements
    propertyNames:
      type: string
      minLength: 1
      maxLength: 64
      pattern: '^[^:\s]+\Z'
      description: a marker label without spaces or ':' (the prefix separator)
    additionalProperties:
      oneOf:
        - type: object
          additionalProperties: false
          required: [landmark]
          properties:
            landmark:
              type: string
              minLength: 1
              description: a landmark of the model (a marker of the KIT set, such as RKNE)
            shift:
              $ref: "#/$defs/offset"
            weight:
              $ref: "#/$defs/weight"
        - type: object
          additionalProperties: false
          required: [segment, offset]
          properties:
            segment:
              type: string
              minLength: 1
              description: a segment of the MMM model (config/model/mmm.yaml), such as r_thigh
            offset:
              $ref: "#/$defs/offset"
            weight:
              $ref: "#/$defs/weight"
      description: a placement, {landmark, shift} or {segment, offset}
$defs:
  weight:
    type: number
    exclusiveMinimum: 0
    maximum: 10
    description: >-
      relative weight of the marker in the IK (default 1; a landmark's own weight): lower for a
      marker whose placement varies between subjects, such as a thigh or shank wand marker
  offset:
    type: array
    minItems: 3
    maxItems: 3
    items:
      type: number
      minimum: -1
      maximum: 1
      description: a coordinate as a fraction of body height
    description: "[x, y, z] in the segment frame, fractions of body height"
