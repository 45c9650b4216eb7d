"""Snakemake entry point: the DuckDB index of the tables and the motion description tree, put
in place only when the privacy gate finds nothing in it."""

from pathlib import Path

from _helpers import configure_logging

from motiondb import privacy
from motiondb.db.index import build_index
from motiondb.layout import TABLES, Layout
from motiondb.taxonomy import load_tree

log = configure_logging(snakemake)  # noqa: F821
inputs, params = snakemake.input, snakemake.params  # noqa: F821
target = Path(snakemake.output[0])  # noqa: F821
layout = Layout(snakemake.config["results"])  # noqa: F821
tables = {name: layout.table(name) for name in TABLES}  # the inputs: files and their parts
tree = load_tree(inputs.tree)
gate = privacy.load_gate(params.private, inputs.privacy)
build_index(tables, tree, target,
            check=lambda built: privacy.require_clean(gate.check_duckdb(f"index/{target.name}",
                                                                        built)))
log.info("index: %d tables, %d tree nodes -> %s", len(tables), len(tree), target)
