# Dataset-wide tables. Per batch: its parts of the partitioned tables (every per-motion table,
# public rows only, tables/<name>/<batch>.parquet). Once: the tables made from the raw dataset's
# metadata and the motions' manifests and statuses, and the run report.


rule table_parts:
    input:
        **{stage: stage_record(stage) for stage in STAGES},
        sample=sample_folder,
    output:
        **{name: LAYOUT.table_part(name, "{batch}") for name in PARTITIONED},
        record=LAYOUT.batch_record("tables", "{batch}"),
    params:
        motions=batch_motions,
    log:
        LAYOUT.log("table_parts", "{batch}.log"),
    benchmark:
        LAYOUT.benchmark("table_parts", "{batch}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/table_parts.py"


rule tables:
    input:
        metadata=metadata_files,
        sample=sample_folder,
        **{stage: stage_records(stage) for stage in STAGES},
        descriptions=stage_records(DESCRIBE),
        calibrations=[LAYOUT.calibration_record] if OPTIONS.reconstruction.calibrate else [],
        part_records=stage_records("tables"),
        fit_summary=part_files("fit_summary"),
        schemas=SCHEMAS,
        taxonomy=TAXONOMY,
    output:
        tables=[LAYOUT.table(name) for name in FILE_TABLES],
        report=LAYOUT.report("run.json"),
        failures=LAYOUT.report("failures.csv"),
    params:
        raw=RAW,
        batches=lambda wildcards: batch_ids(),
    log:
        LAYOUT.log("tables.log"),
    benchmark:
        LAYOUT.benchmark("tables.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/tables.py"
