# The static website: pages, search index, 3D player data and public files below results/site.
# Per-motion inputs: the results the motion pages and the player read.
import glob


SITE_PER_MOTION = (
    "ingest.json", "markers.parquet", "force_plates.parquet", "force_sensors.parquet",
    "imu.parquet",
    "root_poses.parquet", "joint_angles.parquet", "fit_frames.parquet", "object_poses.parquet",
    "subject_calibration.parquet",
    *(f"{name}.parquet" for name in ANALYSED),
)


rule site:
    input:
        tables=[results("tables", f"{name}.parquet") for name in TABLES],
        index=results("index", "motiondb.duckdb"),
        per_motion=lambda w: [
            results("motions", m, name) for m in motion_ids() for name in SITE_PER_MOTION
        ],
        metadata=metadata_files,
        templates=sorted(glob.glob("site/templates/*.html")),
        static=sorted(glob.glob("site/static/*")),
        three="site/node_modules/three/build/three.min.js",
        privacy=results("reports", "privacy.json"),
    output:
        index=results("site", "index.html"),
    params:
        raw=RAW,
    log:
        results("logs", "site.log"),
    benchmark:
        results("benchmarks", "site.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/site.py"
