# Per motion: centre of mass, whole-body angular momentum, support contacts and support poses.


rule analyse_motion:
    input:
        summary=results("motions", "{motion}", "ingest.json"),
        reconstruct_status=results("motions", "{motion}", "reconstruct.json"),
        root_poses=results("motions", "{motion}", "root_poses.parquet"),
        joint_angles=results("motions", "{motion}", "joint_angles.parquet"),
        object_poses=results("motions", "{motion}", "object_poses.parquet"),
        subject_calibration=results("motions", "{motion}", "subject_calibration.parquet"),
        metadata=subject_and_object_files,
    output:
        com=results("motions", "{motion}", "com.parquet"),
        angular_momentum=results("motions", "{motion}", "angular_momentum.parquet"),
        contacts=results("motions", "{motion}", "contacts.parquet"),
        support_poses=results("motions", "{motion}", "support_poses.parquet"),
        status=results("motions", "{motion}", "analysis.json"),
    params:
        raw=RAW,
        timeout_s=config["limits"]["stage_timeout_s"],
    log:
        results("logs", "analysis", "{motion}.log"),
    benchmark:
        results("benchmarks", "analysis", "{motion}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/analyse_motion.py"
