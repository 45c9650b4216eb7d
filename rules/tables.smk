# Dataset-wide tables from the per-motion results and the raw dataset's metadata.


rule tables:
    input:
        metadata=metadata_files,
        manifests=motion_manifests,
        statuses=motion_statuses,
        per_motion=motion_tables,
        schemas=SCHEMAS,
        taxonomy=TAXONOMY,
    output:
        tables=[LAYOUT.table(name) for name in TABLES],
        report=LAYOUT.report("run.json"),
        failures=LAYOUT.report("failures.csv"),
    params:
        raw=RAW,
    log:
        LAYOUT.log("tables.log"),
    conda:
        "../environment.yml"
    script:
        "../scripts/tables.py"
