"""`motiondb object`: an object model (objects/<id>.yaml) from a recording of its markers."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from motiondb.errors import InputError


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `object`."""
    parser.add_argument("file", type=Path, help="C3D file with the object's markers")
    parser.add_argument("--markers", required=True,
                        help="comma-separated marker labels of the object (after --prefix)")
    parser.add_argument("--prefix", default="",
                        help="label prefix of the object's markers (e.g. a subject name)")
    parser.add_argument("--label", help="object label (default: the file name)")
    parser.add_argument("--kind", choices=("manipulated", "environment"), default="manipulated")
    parser.add_argument("--mesh", default="", help="mesh file name for the model")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    import numpy as np
    import yaml

    from motiondb.formats import c3d
    from motiondb.recon.objects import estimate_layout, layout_warning

    recording = c3d.read_c3d(args.file)
    names = [n.strip() for n in args.markers.split(",") if n.strip()]
    columns = {p + label: i for i, (p, label) in
               enumerate(zip(recording.prefixes, recording.labels, strict=True))}
    missing = [n for n in names if args.prefix + n not in columns]
    if missing:
        raise InputError(args.file, f"no markers {', '.join(missing)} with prefix "
                                    f"{args.prefix!r} in the file")
    if len(names) < 3:
        raise InputError(args.file, "an object needs at least 3 markers")
    markers = recording.markers[:, [columns[args.prefix + n] for n in names]]
    layout = estimate_layout(markers)
    warning = layout_warning(args.label or args.file.stem, layout)
    if warning:
        print(f"motiondb: warning: {warning}", file=sys.stderr)
    model = {
        "label": args.label or args.file.stem,
        "kind": args.kind,
        "markers": {n: [round(float(v), 6) for v in p] for n, p in zip(names, layout, strict=True)},
        "mesh": args.mesh,
        "description": f"marker layout estimated from {args.file.name} "
                       f"({int(np.isfinite(markers).all(axis=(1, 2)).sum())} complete frames)",
    }
    print(yaml.safe_dump(model, sort_keys=False), end="")
    return 0
