# Per motion: subjects by marker IK on their scaled MMM models, objects as 6-D poses.


rule reconstruct_motion:
    input:
        manifest=LAYOUT.manifest("{motion}"),
        markers=LAYOUT.motion_table("{motion}", "markers"),
        sensor_frames=LAYOUT.motion_table("{motion}", "sensor_frames"),
        model=MODEL,
        marker_sets=MARKER_SETS,
    output:
        **motion_outputs("reconstruct"),
        mmm=LAYOUT.mmm("{motion}"),
        status=LAYOUT.status("{motion}", "reconstruct"),
    params:
        timeout_s=OPTIONS.stage_timeout_s,
        options=OPTIONS.reconstruction,
    log:
        LAYOUT.log("reconstruct", "{motion}.log"),
    benchmark:
        LAYOUT.benchmark("reconstruct", "{motion}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/reconstruct_motion.py"
