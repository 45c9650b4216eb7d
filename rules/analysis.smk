# Per motion: centre of mass, whole-body angular momentum, support contacts and support poses.


rule analyse_motion:
    input:
        manifest=LAYOUT.manifest("{motion}"),
        reconstruct_status=LAYOUT.status("{motion}", "reconstruct"),
        **{name: LAYOUT.motion_table("{motion}", name)
           for name in ("root_poses", "joint_angles", "object_poses", "subject_calibration")},
        model=MODEL,
    output:
        **motion_outputs("analysis"),
        status=LAYOUT.status("{motion}", "analysis"),
    params:
        timeout_s=OPTIONS.stage_timeout_s,
    log:
        LAYOUT.log("analysis", "{motion}.log"),
    benchmark:
        LAYOUT.benchmark("analysis", "{motion}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/analyse_motion.py"
