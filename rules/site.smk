# The static website: pages, search index, 3D player data and public files below results/site.
# Per-motion inputs: the batch records of the results the motion pages and the player read.
import glob


rule site:
    input:
        unpack(lambda w: {s: stage_records(s)(w) for s in SITE_STAGES}),
        tables=table_files,
        index=LAYOUT.index,
        metadata=metadata_files,
        templates=sorted(glob.glob("site/templates/*.html")),
        static=sorted(glob.glob("site/static/*")),
        three="site/node_modules/three/build/three.min.js",
        privacy=LAYOUT.report("privacy.json"),
        model=MODEL,
    output:
        index=LAYOUT.site / "index.html",
    params:
        private=raw("subjects"),
    log:
        LAYOUT.log("site.log"),
    benchmark:
        LAYOUT.benchmark("site.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/site.py"
