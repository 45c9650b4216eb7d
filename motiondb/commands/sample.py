"""`motiondb sample`: write the bundled synthetic sample dataset (or N walks for scale tests)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `sample`."""
    parser.add_argument("--out", type=Path, required=True, help="folder to write the dataset to")
    parser.add_argument("--walks", type=int, metavar="N",
                        help="instead of the sample, write N short walks (scale tests)")
    parser.add_argument("--seconds", type=float, default=2.0, help="duration of each walk, s")
    parser.add_argument("--no-video", dest="video", action="store_false",
                        help="with --walks: no video files (the workflow without video)")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from motiondb.sample.writer import write_sample, write_scale_sample

    if args.walks is not None:
        ids = write_scale_sample(args.out, args.walks, args.seconds, args.video)
    else:
        ids = write_sample(args.out)
    print(f"wrote {len(ids)} motions to {args.out} (ground truth in {args.out / 'ground_truth'})")
    return 0
