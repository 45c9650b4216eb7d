# Dataset-wide tables from the per-motion results and the raw dataset's metadata.


rule tables:
    input:
        metadata=metadata_files,
        summaries=motion_summaries,
        statuses=motion_statuses,
        per_motion=motion_tables,
    output:
        tables=[results("tables", f"{name}.parquet") for name in TABLES],
        report=results("reports", "run.json"),
        failures=results("reports", "failures.csv"),
    params:
        raw=RAW,
        names=TABLES,
        per_motion=PER_MOTION,
    log:
        results("logs", "tables.log"),
    conda:
        "../environment.yml"
    script:
        "../scripts/tables.py"
