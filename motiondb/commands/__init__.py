"""Subcommands of the `motiondb` command line, with their one-line help.

Each subcommand lives in the module named in :data:`COMMANDS`, which exposes
``register(parser)``: it adds the subcommand's arguments to ``parser`` and sets ``run`` (a
function taking the parsed arguments and returning an exit code). The command line imports only
the module of the subcommand it runs, and a module imports its heavy dependencies (numpy,
pandas, DuckDB, pinocchio, the domain modules) inside ``run``: ``motiondb --help`` and
``motiondb COMMAND --help`` stay fast.
"""

from __future__ import annotations

from typing import NamedTuple


class Command(NamedTuple):
    """A subcommand: the module (below motiondb.commands) that defines it, and its help."""

    module: str
    help: str


COMMANDS: dict[str, Command] = {
    "export": Command("export", "a motion as OpenSim .trc/.mot/ground reactions, BVH or arrays"),
    "fit": Command("fit", "reconstruct one recording on the MMM model (marker IK)"),
    "inspect": Command("inspection", "show what ingestion reads from a C3D file"),
    "model": Command("model", "MMM reference model: report and export"),
    "object": Command(
        "object", "estimate an object's marker layout from a C3D recording (YAML model)"
    ),
    "query": Command("query", "search motions with a boolean tag and facet query"),
    "release": Command(
        "release", "build reproducible release archives from the workflow's results"
    ),
    "sample": Command("sample", "write the synthetic sample raw dataset"),
    "validate": Command(
        "validate", "check a raw dataset (metadata, files, links) before a long run"
    ),
    "verify": Command("verify", "check release checksums, manifests and table schemas"),
}
