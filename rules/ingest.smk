# Per motion: validate the metadata, read the C3D file and videos, write the manifest and the
# per-motion tables of the capture. The one per-motion stage that reads the raw dataset.


rule ingest_motion:
    input:
        unpack(motion_inputs),
        schemas=SCHEMAS,
        marker_sets=MARKER_SETS,
        taxonomy=TAXONOMY,
    output:
        **motion_outputs("ingest"),
        manifest=LAYOUT.manifest("{motion}"),
    params:
        raw=RAW,
        timeout_s=OPTIONS.stage_timeout_s,
    log:
        LAYOUT.log("ingest", "{motion}.log"),
    conda:
        "../environment.yml"
    script:
        "../scripts/ingest_motion.py"
