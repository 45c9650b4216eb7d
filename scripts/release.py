"""Snakemake entry point: the release archives, SHA256SUMS and release.json."""

from pathlib import Path

from _helpers import configure_logging

from motiondb.release.archive import build_release

log = configure_logging(snakemake)  # noqa: F821
params, output = snakemake.params, snakemake.output  # noqa: F821
out = Path(output.index).parent
results_root = out.parent  # <results>/release/release.json
index = build_release(results_root, params.raw, out, part_max_mb=params.options.part_max_mb,
                      date=params.options.date, progress=log.info)
log.info("release %s %s (%s): %d archives, %d bytes", index["name"], index["version"],
         index["date"], len(index["archives"]), sum(a["bytes"] for a in index["archives"]))
