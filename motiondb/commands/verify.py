"""`motiondb verify`: check a release folder, an archive or an unpacked release; unpack safely."""

from __future__ import annotations

import argparse
from pathlib import Path

from motiondb.errors import InputError


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `verify`."""
    parser.add_argument("path", type=Path,
                        help="a release folder (with SHA256SUMS), an archive or an unpacked "
                             "release folder")
    parser.add_argument("--extract", type=Path, metavar="DIR",
                        help="after verifying the archive PATH, unpack it safely into DIR")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from motiondb.release.verify import safe_extract, verify_path

    if args.extract and not args.path.is_file():
        raise InputError(args.path, "--extract needs an archive file")
    report = verify_path(args.path)
    for line in report.checked:
        print(f"checked {line}")
    for line in report.warnings:
        print(f"warning: {line}")
    for line in report.problems:
        print(f"PROBLEM: {line}")
    if not report.ok:
        print(f"{args.path}: {len(report.problems)} problem(s)")
        return 1
    if args.extract:
        files = safe_extract(args.path, args.extract)
        print(f"unpacked {len(files)} files into {args.extract}")
    print(f"{args.path}: verified")
    return 0
