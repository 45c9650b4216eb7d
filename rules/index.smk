# The DuckDB index: the tables, the motion description tree and the tag search tables.


rule index:
    input:
        tables=table_files,
        tree=TAXONOMY,
        privacy=LAYOUT.report("privacy.json"),
        metadata=metadata_files,
    output:
        LAYOUT.index,
    params:
        private=raw("subjects"),
    log:
        LAYOUT.log("index.log"),
    benchmark:
        LAYOUT.benchmark("index.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/index.py"
