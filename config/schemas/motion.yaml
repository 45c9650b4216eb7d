# Schema of <root>/motions/<id>/motion.yaml: one recorded trial and its files.
# The motion id is the folder name (a slug, see dataset.yaml). File paths are relative to the
# motion folder. References to subjects, objects, institutions, projects, tags and marker sets
# are checked by motiondb.raw.checks after this schema, which gives "did you mean" suggestions;
# so are repeated tags and files (also through links), and the files on disk.
$schema: https://json-schema.org/draft/2020-12/schema
$id: https://motiondb.invalid/schemas/motion.yaml
title: MotionDB motion
type: object
additionalProperties: false
required: [subjects, date, institution, project, files]
properties:
  subjects:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [id, marker_set]
      properties:
        id: {$ref: '#/$defs/subject'}
        marker_set:
          type: string
          minLength: 1
          description: the name of the marker set worn, such as 'kit'
        prefix: {$ref: '#/$defs/prefix'}
        static_trial:
          $ref: '#/$defs/relpath'
          description: the path of the subject's static (reference pose) C3D trial
  objects:
    type: array
    items:
      type: object
      additionalProperties: false
      required: [id]
      properties:
        id: {$ref: '#/$defs/object'}
        prefix: {$ref: '#/$defs/prefix'}
  tags:
    type: array
    items:
      type: string
      minLength: 1
      description: a term of the motion description tree
  date:
    type: string
    pattern: '^\d{4}-\d{2}-\d{2}$'
    description: the recording date as YYYY-MM-DD
  session:
    type: string
    pattern: '^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$'
    description: the capture session (default the date); each subject is calibrated once per session
  institution:
    type: string
    minLength: 1
    description: the id of an institution in dataset.yaml
  project:
    type: string
    minLength: 1
    description: the id of a project in dataset.yaml
  comment:
    type: string
    description: free text about the trial
  files:
    type: array
    minItems: 1
    items: {$ref: '#/$defs/file'}
$defs:
  subject:
    type: string
    minLength: 1
    description: the id of a subject (a file subjects/<id>.yaml)
  object:
    type: string
    minLength: 1
    description: the id of an object (a file objects/<id>.yaml)
  prefix:
    type: string
    description: the prefix of this entity's marker labels in the C3D file ('' for none)
  relpath:
    type: string
    minLength: 1
    maxLength: 1024
    description: a path relative to the motion folder
  file:
    type: object
    additionalProperties: false
    required: [path, kind, visibility]
    properties:
      path: {$ref: '#/$defs/relpath'}
      kind:
        enum: [c3d, video, force, imu, other]
      visibility:
        enum: [public, protected, internal]
      sync_offset_s:
        type: number
        minimum: -86400
        maximum: 86400
        description: >-
          the offset in seconds between this file's clock and the C3D clock
          (t_file = t_c3d + sync_offset_s), at most a day either way
      camera:
        type: string
        minLength: 1
        description: the name of the camera that recorded the video
    allOf:
      - if: {required: [kind], properties: {kind: {const: video}}}
        then:
          required: [sync_offset_s]
          properties:
            sync_offset_s:
              description: video time minus capture time, in seconds (t_video = t_c3d + sync_offset_s)
        else:
          properties:
            camera: {not: {}, description: a camera is named only for video files}
      - if: {required: [kind], properties: {kind: {const: c3d}}}
        then:
          properties:
            sync_offset_s:
              not: {}
              description: no offset for the C3D file, which is the motion's time reference
