"""`motiondb release`: build the release archives from a workflow results folder."""

from __future__ import annotations

import argparse
from pathlib import Path

# motiondb.release.archive.DEFAULT_PART_MAX_MB, without importing it for --help
DEFAULT_PART_MAX_MB = 2000.0


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `release`."""
    parser.add_argument("--results", type=Path, default=Path("results"),
                        help="the workflow's results folder (default: results)")
    parser.add_argument("--raw", type=Path,
                        help="the raw dataset (default: <results>/sample, the bundled sample)")
    parser.add_argument("--out", type=Path, help="output folder (default: <results>/release)")
    parser.add_argument("--part-max-mb", type=float, default=DEFAULT_PART_MAX_MB,
                        help=f"size cap of a data archive, MB (default: {DEFAULT_PART_MAX_MB:g})")
    parser.add_argument("--date", help="release date YYYY-MM-DD (default: the day of "
                        "SOURCE_DATE_EPOCH, else today, UTC)")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from motiondb.release.archive import build_release

    out = args.out or args.results / "release"
    index = build_release(args.results, args.raw or args.results / "sample", out,
                          part_max_mb=args.part_max_mb, date=args.date, progress=print)
    total = sum(a["bytes"] for a in index["archives"])
    print(f"{index['name']} {index['version']} ({index['date']}): {len(index['archives'])} "
          f"archives, {total / 1e6:.1f} MB in {out}")
    return 0
