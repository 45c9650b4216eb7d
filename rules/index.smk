# The DuckDB index: the tables, the motion description tree and the tag search tables.


rule index:
    input:
        tables=[results("tables", f"{name}.parquet") for name in TABLES],
        tree="taxonomy/motion_description_tree.yaml",
        privacy=results("reports", "privacy.json"),
    output:
        results("index", "motiondb.duckdb"),
    params:
        raw=RAW,
    log:
        results("logs", "index.log"),
    conda:
        "../environment.yml"
    script:
        "../scripts/index.py"
