# Per batch of motions: subjects by marker IK on their scaled MMM models (calibrated per session
# with ik.calibrate: then every batch depends on the calibrate job), objects as 6-D poses.


rule reconstruct:
    input:
        ingest=stage_record("ingest"),
        calibrations=[LAYOUT.calibration_record] if OPTIONS.reconstruction.calibrate else [],
        sample=sample_folder,
        model=MODEL,
        marker_sets=MARKER_SETS,
    output:
        LAYOUT.batch_record("reconstruct", "{batch}"),
    params:
        motions=batch_motions,
        timeout_s=OPTIONS.stage_timeout_s,
        options=OPTIONS.reconstruction,
    log:
        LAYOUT.log("reconstruct", "{batch}.log"),
    benchmark:
        LAYOUT.benchmark("reconstruct", "{batch}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/reconstruct.py"
