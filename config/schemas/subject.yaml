# Schema of <root>/subjects/<id>.yaml: one recorded person. The id is the file name.
# Height and mass in SI units, manual anthropometric measurements in millimetres (KIT database
# convention). `private` is kept apart by the loader and never published. Plausibility checks
# that compare values (e.g. a measurement below the body height) are done by motiondb.raw.checks.
$schema: https://json-schema.org/draft/2020-12/schema
$id: https://motiondb.invalid/schemas/subject.yaml
title: MotionDB subject
type: object
additionalProperties: false
required: [sex, height, mass]
properties:
  sex:
    enum: [female, male, other, unknown]
  age:
    type: number
    minimum: 0
    maximum: 120
    description: age at recording in years
  height:
    type: number
    exclusiveMinimum: 0
    description: body height in metres
  mass:
    type: number
    exclusiveMinimum: 0
    description: body mass in kilograms
  anthropometrics:
    type: object
    additionalProperties: false
    properties:
      total_leg: {$ref: '#/$defs/measurement'}
      thigh: {$ref: '#/$defs/measurement'}
      shank: {$ref: '#/$defs/measurement'}
      foot_shank: {$ref: '#/$defs/measurement'}
      foot: {$ref: '#/$defs/measurement'}
      pelvis: {$ref: '#/$defs/measurement'}
      pelvis_width: {$ref: '#/$defs/measurement'}
      trunk: {$ref: '#/$defs/measurement'}
      abdomen: {$ref: '#/$defs/measurement'}
      thorax: {$ref: '#/$defs/measurement'}
      thorax_abdomen: {$ref: '#/$defs/measurement'}
      head_neck: {$ref: '#/$defs/measurement'}
      shoulder: {$ref: '#/$defs/measurement'}
      shoulder_offset: {$ref: '#/$defs/measurement'}
      upper_arm: {$ref: '#/$defs/measurement'}
      forearm: {$ref: '#/$defs/measurement'}
      forearm_hand: {$ref: '#/$defs/measurement'}
      total_arm: {$ref: '#/$defs/measurement'}
      hand: {$ref: '#/$defs/measurement'}
      hand_length: {$ref: '#/$defs/measurement'}
      hand_width: {$ref: '#/$defs/measurement'}
      wrist_width: {$ref: '#/$defs/measurement'}
      elbow_width: {$ref: '#/$defs/measurement'}
      knee_width: {$ref: '#/$defs/measurement'}
      ankle_width: {$ref: '#/$defs/measurement'}
  private:
    type: object
    description: private details (name, contact, ...), never published
$defs:
  measurement:
    type: [number, 'null']
    exclusiveMinimum: 0
    description: a length in millimetres (null or left out when not measured)
