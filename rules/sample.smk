# The bundled synthetic sample dataset (only when no raw dataset is configured).


checkpoint sample_dataset:
    output:
        directory(LAYOUT.sample),
    log:
        LAYOUT.log("sample_dataset.log"),
    benchmark:
        LAYOUT.benchmark("sample_dataset.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/sample_dataset.py"
