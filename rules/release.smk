# Release archives (`snakemake release`): reproducible, checksummed tarballs of the published
# dataset below <results>/release (layout in motiondb/release/archive.py). Not part of `all`:
# it copies every published file into compressed archives once more, a maintainer's publishing
# step. Inputs: what the archives hold (tables, the session calibrations, MMM XML, the motions'
# raw files as ingestion found them, anonymised videos, taxonomy) and what they are made from
# (dataset, subject and object files, templates).
import glob


rule release:
    input:
        tables=table_files,
        calibrations=[LAYOUT.calibration_record] if OPTIONS.reconstruction.calibrate else [],
        mmm=stage_records("reconstruct"),
        raw=stage_records("ingest"),
        videos=stage_records("video"),
        metadata=metadata_files,
        taxonomy=sorted(glob.glob("taxonomy/*")),
        model=MODEL,
        templates=sorted(glob.glob("config/release/*")),
        privacy=LAYOUT.report("privacy.json"),
    output:
        index=LAYOUT.release / "release.json",
        sums=LAYOUT.release / "SHA256SUMS",
        script=LAYOUT.release / "release.js",
    params:
        raw=RAW,
        options=OPTIONS.release,
    log:
        LAYOUT.log("release.log"),
    benchmark:
        LAYOUT.benchmark("release.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/release.py"
