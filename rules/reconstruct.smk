# Per motion: subjects by marker IK on their scaled MMM models, objects as 6-D poses.


rule reconstruct_motion:
    input:
        summary=results("motions", "{motion}", "ingest.json"),
        markers=results("motions", "{motion}", "markers.parquet"),
        sensor_frames=results("motions", "{motion}", "sensor_frames.parquet"),
        metadata=subject_and_object_files,
    output:
        root_poses=results("motions", "{motion}", "root_poses.parquet"),
        joint_angles=results("motions", "{motion}", "joint_angles.parquet"),
        fit_frames=results("motions", "{motion}", "fit_frames.parquet"),
        fit_summary=results("motions", "{motion}", "fit_summary.parquet"),
        object_poses=results("motions", "{motion}", "object_poses.parquet"),
        subject_calibration=results("motions", "{motion}", "subject_calibration.parquet"),
        mmm=results("motions", "{motion}", "motion.xml"),
        status=results("motions", "{motion}", "reconstruct.json"),
    params:
        raw=RAW,
        timeout_s=config["limits"]["stage_timeout_s"],
        ik=config["ik"],
    log:
        results("logs", "reconstruct", "{motion}.log"),
    benchmark:
        results("benchmarks", "reconstruct", "{motion}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/reconstruct_motion.py"
