"""The `motiondb` command line: one subcommand per domain (see `motiondb --help`)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from importlib import import_module

from motiondb import __version__
from motiondb.commands import COMMANDS
from motiondb.errors import MotionDBError


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """Return the top-level parser listing every subcommand; only ``command``'s module is
    imported and its arguments added (the others parse nothing but are listed with their
    help)."""
    parser = argparse.ArgumentParser(
        prog="motiondb",
        description="MotionDB: whole-body motion capture to an MMM motion database.",
    )
    parser.add_argument("--version", action="version", version=f"motiondb {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, spec in COMMANDS.items():
        subparser = sub.add_parser(name, help=spec.help)
        if name == command:
            import_module(f"motiondb.commands.{spec.module}").register(subparser)
    return parser


def _run(argv: Sequence[str]) -> int:
    command = next((arg for arg in argv if not arg.startswith("-")), None)
    args = build_parser(command).parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except MotionDBError as exc:
        print(f"motiondb: error: {exc}", file=sys.stderr)
        return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code (2 on bad input). Output into a
    pipe that closes early (``| head``) ends quietly with status 1, as Python's documentation
    of SIGPIPE recommends."""
    try:
        try:
            return _run(sys.argv[1:] if argv is None else list(argv))
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        # Python flushes stdout again at exit: point it at devnull so that stays quiet.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
