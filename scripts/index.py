"""Snakemake entry point: the DuckDB index of the tables and the motion description tree,
put in place only after the privacy gate found nothing in it."""

import os
from pathlib import Path

from _helpers import configure_logging

from motiondb import privacy
from motiondb.index import build_index
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
target = Path(snakemake.output[0])  # noqa: F821
staged = target.with_name(f".{target.name}.gate")
tables = {Path(path).stem: Path(path) for path in inputs.tables}
tree = load_tree(inputs.tree)
build_index(tables, tree, staged)
try:
    gate = privacy.load_gate(params.raw, inputs.privacy)
    privacy.require_clean(gate.check_duckdb(f"index/{target.name}", staged))
    os.replace(staged, target)
finally:
    staged.unlink(missing_ok=True)
log.info("index: %d tables, %d tree nodes -> %s", len(tables), len(tree), target)
