"""Fault-injection benchmark: the workflow and the release killed with SIGKILL at random points,
then rerun; the outputs must equal an uninterrupted run's.

On the hostile lab of the test suite (``tests/lab.py``: five short walks, three of which fail in
ingestion or reconstruction, one with internal capture data), from a checkout of its own:

1. a reference run (its duration sets the range of the kill times) and its release;
2. ``--kills`` runs killed at a random moment (uniform over the reference duration, seeded),
   each followed by a check that every Parquet and JSON file in place is complete, and by a
   rerun whose published files (tables, site, MMM XML, reports) and index contents must equal
   the reference's;
3. ``--kills`` release builds killed at random moments, then rebuilt: SHA256SUMS must equal the
   reference's, and no archive in place may be truncated.

Prints one row per kill (moment, the last job started, partial files found, outcome of the rerun)
and the totals; exits 1 when any fault was not survived.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import pyarrow.parquet as pq

from motiondb.db import index
from tests.lab import checkout, hostile_lab, published, workflow_command

SEED = 14
RELEASE_DATE = "2024-05-01"


def partial_files(results: Path) -> list[str]:
    """Parquet, JSON and gzip files in place that cannot be read to their end."""
    bad = []
    for path in sorted(results.rglob("*")):
        try:
            if path.suffix == ".parquet":
                pq.read_table(path)
            elif path.suffix == ".json":
                json.loads(path.read_text())
            elif path.suffix == ".gz":
                with gzip.open(path) as handle:
                    while handle.read(1 << 20):
                        pass
        except (OSError, ValueError, EOFError) as exc:
            bad.append(f"{path.relative_to(results)} ({type(exc).__name__})")
    return bad


def _running(log: Path) -> str:
    """The rule of the last job the workflow's output announced."""
    rules = [line.split()[-1].rstrip(":") for line in log.read_text(errors="replace").splitlines()
             if line.startswith(("rule ", "localrule "))]
    return rules[-1] if rules else "(planning)"


def _killed_at(command: list[str], cwd: Path, after_s: float, log: Path) -> float:
    """Start ``command``, SIGKILL its process group after ``after_s``; the time it ran."""
    with open(log, "w") as sink:
        started = time.monotonic()
        process = subprocess.Popen(command, cwd=cwd, stdout=sink, stderr=subprocess.STDOUT,
                                   start_new_session=True)
        try:
            process.wait(timeout=after_s)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        return time.monotonic() - started


def _release(results: Path, raw: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "motiondb", "release", "--results", str(results), "--raw",
            str(raw), "--out", str(out), "--date", RELEASE_DATE]


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the benchmark; print one row per fault and the totals (``pinning`` is undone: the
    workflow runs as users run it, on every core)."""
    parser = argparse.ArgumentParser(prog="python -m bench faults",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--kills", type=int, default=8, help="kills of each kind (default 8)")
    parser.add_argument("--seed", type=int, default=SEED)
    args = parser.parse_args(list(argv))
    rng = random.Random(args.seed)
    os.sched_setaffinity(0, range(os.cpu_count() or 1))  # the workflow uses both cores
    with tempfile.TemporaryDirectory(prefix="motiondb-faults-") as folder:
        base = Path(folder)
        raw = base / "raw"
        hostile_lab(raw)
        work = checkout(base / "checkout")
        reference = base / "reference"
        began = time.monotonic()
        subprocess.run(workflow_command(raw, reference), cwd=work, capture_output=True)
        duration = time.monotonic() - began
        expected, expected_index = published(reference), index.contents(
            reference / "index" / "motiondb.duckdb")
        subprocess.run(_release(reference, raw, base / "release-0"), check=True,
                       capture_output=True)
        sums = (base / "release-0" / "SHA256SUMS").read_text()
        print(f"reference run: {duration:.1f} s wall on {os.cpu_count()} cores (the benchmark "
              f"process unpinned); load {os.getloadavg()[0]:.1f}; {len(expected)} published "
              "files")
        print(f"{'kill':>4} {'at (s)':>7} {'last job started':<20} {'partial':>7}  rerun")
        survived, rows = 0, 0
        for k in range(1, args.kills + 1):
            results, log = base / f"run-{k}", base / f"run-{k}.log"
            ran = _killed_at(workflow_command(raw, results), work,
                             rng.uniform(0.5, duration), log)
            partial = partial_files(results)
            subprocess.run(workflow_command(raw, results), cwd=work, capture_output=True)
            equal = (published(results) == expected and index.contents(
                results / "index" / "motiondb.duckdb") == expected_index)
            survived += equal and not partial
            rows += 1
            print(f"{k:>4} {ran:>7.1f} {_running(log):<20} {len(partial):>7}  "
                  f"{'identical' if equal else 'DIFFERENT'}")
        build = time.monotonic()
        subprocess.run(_release(reference, raw, base / "release-t"), check=True,
                       capture_output=True)
        release_s = time.monotonic() - build
        for k in range(1, args.kills + 1):
            out = base / f"release-{k}"
            ran = _killed_at(_release(reference, raw, out), work, rng.uniform(0.2, release_s),
                             base / f"release-{k}.log")
            partial = partial_files(out) if out.exists() else []
            subprocess.run(_release(reference, raw, out), check=True, capture_output=True)
            equal = (out / "SHA256SUMS").read_text() == sums
            survived += equal and not partial
            rows += 1
            print(f"{k:>4} {ran:>7.1f} {'release':<20} {len(partial):>7}  "
                  f"{'identical' if equal else 'DIFFERENT'}")
    print(f"faults injected: {rows}, survived: {survived} (outputs equal to an uninterrupted "
          "run, no partial file in place)")
    return 0 if survived == rows else 1
