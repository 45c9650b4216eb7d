# Per batch of motions: centre of mass, whole-body angular momentum, support contacts and poses.


rule analysis:
    input:
        reconstruct=stage_record("reconstruct"),
        sample=sample_folder,
        model=MODEL,
    output:
        LAYOUT.batch_record("analysis", "{batch}"),
    params:
        motions=batch_motions,
        timeout_s=OPTIONS.stage_timeout_s,
    log:
        LAYOUT.log("analysis", "{batch}.log"),
    benchmark:
        LAYOUT.benchmark("analysis", "{batch}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/analysis.py"
