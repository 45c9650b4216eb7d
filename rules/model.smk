# The MMM reference model scaled to the configured reference subject, with its exports.


rule model_exports:
    input:
        model=MODEL,
        marker_sets=MARKER_SETS,
    output:
        report=LAYOUT.model("mmm_report.json"),
        urdf=LAYOUT.model("mmm.urdf"),
        osim=LAYOUT.model("mmm.osim"),
        mmm=LAYOUT.model("mmm.xml"),
    params:
        options=OPTIONS.model,
    log:
        LAYOUT.log("model_exports.log"),
    benchmark:
        LAYOUT.benchmark("model_exports.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/model_exports.py"
