# The privacy gate (motiondb.privacy): the tables hold no subject's private value and nothing
# that the visibility of its source withholds; the index and the site are built only after it
# passed, and they, the site's files and the release's members are checked again as written.


rule privacy:
    input:
        tables=[results("tables", f"{name}.parquet") for name in TABLES],
        summaries=motion_summaries,
        statuses=motion_statuses,
        metadata=metadata_files,
    output:
        results("reports", "privacy.json"),
    params:
        raw=RAW,
    log:
        results("logs", "privacy.log"),
    conda:
        "../environment.yml"
    script:
        "../scripts/privacy.py"
