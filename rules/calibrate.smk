# With ik.calibrate: each subject's calibration per capture session, fitted on frames pooled over
# a few of its motions of the session (motiondb.recon.session) and kept while its sources are
# unchanged. One job for the dataset; every reconstruct batch reads its record.


rule calibrate:
    input:
        ingest=stage_records("ingest"),
        sample=sample_folder,
        model=MODEL,
        marker_sets=MARKER_SETS,
    output:
        LAYOUT.calibration_record,
    params:
        options=OPTIONS.calibration,
        reconstruction=OPTIONS.reconstruction,
        timeout_s=OPTIONS.stage_timeout_s,
    log:
        LAYOUT.log("calibrate.log"),
    benchmark:
        LAYOUT.benchmark("calibrate.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/calibrate.py"
