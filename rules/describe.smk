# Per batch of motions: their descriptions (tags, comment) from their motion.yaml files, apart
# from the capture, so that editing them reruns this job and the dataset-wide steps only. Its
# raw inputs: the batch's trigger file (its motion.yaml files and the subject files they name).


rule describe:
    input:
        raw=batch_trigger(DESCRIBE, describe_job),
        sample=sample_folder,
        schemas=SCHEMAS,
        taxonomy=TAXONOMY,
    output:
        LAYOUT.batch_record(DESCRIBE, "{batch}"),
    params:
        raw=RAW,
        motions=batch_motions,
    log:
        LAYOUT.log("describe", "{batch}.log"),
    benchmark:
        LAYOUT.benchmark("describe", "{batch}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/describe.py"
