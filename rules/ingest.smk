# Per batch of motions: validate each motion's capture metadata, read its C3D file and videos,
# write its manifest and per-motion tables of the capture. The one per-motion stage that reads
# the raw dataset. Output: the batch record (motiondb.jobs.batches); the motions' files are
# listed there. The motions' descriptions (tags, comment) are the describe rule's. Its raw
# inputs: the batch's trigger file, rewritten while planning when what a motion.yaml says
# about the capture or any raw file it reads changed (a description edit does not rerun it).


rule ingest:
    input:
        raw=batch_trigger("ingest", ingest_job),
        sample=sample_folder,
        schemas=SCHEMAS,
        marker_sets=MARKER_SETS,
    output:
        LAYOUT.batch_record("ingest", "{batch}"),
    params:
        raw=RAW,
        motions=batch_motions,
        timeout_s=OPTIONS.stage_timeout_s,
    log:
        LAYOUT.log("ingest", "{batch}.log"),
    benchmark:
        LAYOUT.benchmark("ingest", "{batch}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/ingest.py"
