"""`motiondb inspect FILE.c3d [--json]`: what C3D ingestion reads from one file
(:mod:`motiondb.formats.c3d_summary`). A file that cannot be read is an InputError: one line
naming the file, exit status 2 (:func:`motiondb.cli.main`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `inspect`."""
    parser.description = (
        "Markers, rates, analog channels, force plates, events, the detected marker set and "
        "warnings of one C3D file; a file that cannot be read exits with status 2."
    )
    parser.add_argument("file", type=Path, metavar="FILE.c3d", help="C3D file to inspect")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from motiondb.formats.c3d import read_c3d
    from motiondb.formats.c3d_summary import format_summary, inspect_summary, marker_set_labels

    summary = inspect_summary(read_c3d(args.file), marker_set_labels())
    print(json.dumps(summary, indent=2, allow_nan=False) if args.json else format_summary(summary))
    return 0
