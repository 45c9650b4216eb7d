"""`motiondb export`: a reconstructed motion in a format other tools read (OpenSim, BVH,
NumPy arrays), from a results folder."""

from __future__ import annotations

import argparse
from pathlib import Path

FORMATS = ("trc", "mot", "grf", "bvh", "npz")  # motiondb.export.FORMATS (tested equal)


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `export`."""
    parser.add_argument("motion", help="motion id")
    parser.add_argument("--format", choices=FORMATS, required=True,
                        help="trc (OpenSim markers), mot (OpenSim coordinates and model), grf "
                             "(OpenSim ground reactions), bvh (MMM skeleton), npz (arrays)")
    parser.add_argument("--results", type=Path, default=Path("results"),
                        help="the workflow's results folder (default results)")
    parser.add_argument("--out", type=Path, default=Path("."),
                        help="folder for the files (default the current folder)")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from motiondb.errors import InputError
    from motiondb.export import export_motion
    from motiondb.files import write_atomic
    from motiondb.layout import Layout

    if not Layout(args.results).motion_dir(args.motion).is_dir():
        raise InputError(Layout(args.results).motion_dir(args.motion),
                         f"no results of motion {args.motion!r} here")
    files = export_motion(args.results, args.motion, args.format)
    if not files:
        raise InputError(Layout(args.results).motion_dir(args.motion),
                         f"motion {args.motion}: nothing to export as {args.format} "
                         "(ingestion failed, no markers or no fitted frame)")
    for name, data in sorted(files.items()):
        write_atomic(args.out / name, data)
        print(args.out / name)
    return 0
