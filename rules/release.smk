# Release archives (`snakemake release`): reproducible, checksummed tarballs of the published
# dataset below <results>/release (layout in motiondb/release.py). Not part of `all`: it copies
# every published file into compressed archives once more, a maintainer's publishing step.
# Inputs: what the archives hold (tables, MMM XML, the motions' raw files and anonymised
# videos, taxonomy) and what they are made from (dataset, subject and object files, templates).
import glob
from types import SimpleNamespace


rule release:
    input:
        tables=[results("tables", f"{name}.parquet") for name in TABLES],
        mmm=lambda w: [results("motions", m, "motion.xml") for m in motion_ids()],
        files=lambda w: sorted({
            f
            for m in motion_ids()
            for f in motion_inputs(SimpleNamespace(motion=m)).get("files", [])
        }),
        videos=lambda w: [results("motions", m, "video") for m in motion_ids()],
        metadata=metadata_files,
        taxonomy=sorted(glob.glob("taxonomy/*")),
        templates=sorted(glob.glob("config/release/*")),
        privacy=results("reports", "privacy.json"),
    output:
        index=results("release", "release.json"),
        sums=results("release", "SHA256SUMS"),
        script=results("release", "release.js"),
    params:
        raw=RAW,
        part_max_mb=config["release"]["part_max_mb"],
        date=config["release"]["date"],
    log:
        results("logs", "release.log"),
    benchmark:
        results("benchmarks", "release.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/release.py"
