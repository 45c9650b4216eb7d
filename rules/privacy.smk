# The privacy gate (motiondb.privacy): the tables hold no subject's private value and nothing
# that the visibility of its source withholds; the index and the site are built only after it
# passed, and they, the site's files and the release's members are checked again as written.
# The subjects' private values exist only in the raw dataset's subject files, which the gate
# reads wherever it is applied (metadata_files).


rule privacy:
    input:
        tables=table_files,
        ingest=stage_records("ingest"),
        video=stage_records("video"),
        metadata=metadata_files,
    output:
        LAYOUT.report("privacy.json"),
    params:
        private=raw("subjects"),
    log:
        LAYOUT.log("privacy.log"),
    benchmark:
        LAYOUT.benchmark("privacy.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/privacy.py"
