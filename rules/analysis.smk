# Per batch of motions: centre of mass, whole-body angular momentum, support contacts and poses,
# inverse dynamics (joint torques, root residuals).


rule analysis:
    input:
        ingest=stage_record("ingest"),
        reconstruct=stage_record("reconstruct"),
        sample=sample_folder,
        model=MODEL,
    output:
        LAYOUT.batch_record("analysis", "{batch}"),
    params:
        motions=batch_motions,
        options=OPTIONS.dynamics,
        timeout_s=OPTIONS.stage_timeout_s,
    log:
        LAYOUT.log("analysis", "{batch}.log"),
    benchmark:
        LAYOUT.benchmark("analysis", "{batch}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/analysis.py"
