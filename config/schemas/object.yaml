# Schema of <root>/objects/<id>.yaml: a rigid object or environment element with markers.
# The id is the file name; the mesh path is relative to the objects/ folder.
$schema: https://json-schema.org/draft/2020-12/schema
$id: https://motiondb.invalid/schemas/object.yaml
title: MotionDB object model
type: object
additionalProperties: false
required: [label, kind, markers, mesh]
properties:
  label:
    type: string
    minLength: 1
    description: a short human-readable name such as 'cup'
  kind:
    enum: [manipulated, environment]
  markers:
    type: object
    minProperties: 3
    description: marker names mapped to positions; a rigid pose needs three markers
    propertyNames:
      type: string
      minLength: 1
      description: a marker name (text)
    additionalProperties:
      type: array
      minItems: 3
      maxItems: 3
      items:
        type: number
        minimum: -100
        maximum: 100
        description: a coordinate in metres, within 100 m of the object frame's origin
      description: a position [x, y, z] in metres in the object frame
  mesh:
    type: string
    minLength: 1
    description: the path of the mesh file, relative to the objects/ folder
  mass:
    type: number
    exclusiveMinimum: 0
    description: the object's mass in kilograms
  description:
    type: string
    description: a free-text description
