# Schema of <root>/dataset.yaml: what the raw dataset is, who recorded it, how to cite it.
# Written in YAML, applied as JSON Schema Draft 2020-12 by motiondb.raw.documents. The `description`
# of a constrained value is used verbatim as the "expected ..." part of error messages.
# $defs/slug is the one definition of ids (also for subject, object and motion ids).
$schema: https://json-schema.org/draft/2020-12/schema
$id: https://motiondb.invalid/schemas/dataset.yaml
title: MotionDB raw dataset description
type: object
additionalProperties: false
required: [name, version, license, citation, institutions, projects]
properties:
  name:
    type: string
    minLength: 1
    description: the dataset's human-readable name
  version:
    type: string
    pattern: '^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)(?:-((?:0|[1-9]\d*|\d*[a-zA-Z-][0-9a-zA-Z-]*)(?:\.(?:0|[1-9]\d*|\d*[a-zA-Z-][0-9a-zA-Z-]*))*))?(?:\+([0-9a-zA-Z-]+(?:\.[0-9a-zA-Z-]+)*))?$'
    description: a semantic version such as '1.0.0' (quoted, three numbers)
  license:
    type: string
    pattern: '^[A-Za-z0-9][A-Za-z0-9.+-]*$'
    description: an SPDX license identifier such as 'CC-BY-4.0' or 'MIT'
  citation:
    type: object
    additionalProperties: false
    required: [text]
    properties:
      text:
        type: string
        minLength: 1
        description: the reference to cite, as plain text
      doi:
        type: string
        pattern: '^10\.\d{4,9}/\S+$'
        description: a bare DOI such as '10.1109/ICAR.2015.7251476' (without https://doi.org/)
  institutions:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [id, name, country]
      properties:
        id: {$ref: '#/$defs/slug'}
        name: {type: string, minLength: 1, description: the institution's full name}
        country:
          type: string
          pattern: '^[A-Z]{2}$'
          description: an ISO 3166-1 alpha-2 country code such as 'DE' (quote 'NO')
  projects:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [id, name, institution]
      properties:
        id: {$ref: '#/$defs/slug'}
        name: {type: string, minLength: 1, description: the project's full name}
        institution:
          type: string
          minLength: 1
          description: the id of the institution that runs the project
  description:
    type: string
    description: a free-text description of the dataset
  homepage:
    type: string
    pattern: '^https?://\S+$'
    description: an http(s) URL
$defs:
  slug:
    type: string
    # (?!\n): without it, Python's `$` (jsonschema's) also matches before a final newline.
    pattern: '^[a-z0-9](?:[a-z0-9_-]{0,62}[a-z0-9])?$(?!\n)'
    description: >-
      an id of 1-64 lower-case letters, digits, '-' or '_', starting and ending with a letter
      or digit
