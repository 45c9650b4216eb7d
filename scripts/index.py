"""Snakemake entry point: the DuckDB index of the tables and the motion description tree."""

from pathlib import Path

from _logging import configure_logging

from motiondb.index import build_index
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
inputs = snakemake.input  # noqa: F821
tables = {Path(path).stem: Path(path) for path in inputs.tables}
tree = load_tree(inputs.tree)
build_index(tables, tree, snakemake.output[0])  # noqa: F821
log.info("index: %d tables, %d tree nodes -> %s", len(tables), len(tree), snakemake.output[0])  # noqa: F821
