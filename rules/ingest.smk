# Per motion: validate the metadata, read the C3D file and videos, write per-motion tables.


rule ingest_motion:
    input:
        unpack(motion_inputs),
    output:
        summary=results("motions", "{motion}", "ingest.json"),
        markers=results("motions", "{motion}", "markers.parquet"),
        analog=results("motions", "{motion}", "analog.parquet"),
        force_plates=results("motions", "{motion}", "force_plates.parquet"),
        force_sensors=results("motions", "{motion}", "force_sensors.parquet"),
        imu=results("motions", "{motion}", "imu.parquet"),
        sensor_frames=results("motions", "{motion}", "sensor_frames.parquet"),
        events=results("motions", "{motion}", "events.parquet"),
    params:
        raw=RAW,
        timeout_s=config["limits"]["stage_timeout_s"],
    log:
        results("logs", "ingest", "{motion}.log"),
    conda:
        "../environment.yml"
    script:
        "../scripts/ingest_motion.py"
