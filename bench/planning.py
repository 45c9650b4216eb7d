"""Planning benchmark: the cost of a workflow dry run as the motion count grows.

Writes two raw datasets of short synthetic walks (``motiondb sample --walks N --seconds S
--no-video``, N = ``--small`` and ``--large``), then times ``snakemake -n --quiet`` on each into a
fresh, empty results folder, ``--repeats`` times, from the project root as a user runs it (the
workflow profile is picked up; the process is not pinned to one core). Figures per size: wall
seconds and CPU seconds (user + system of the finished child processes, from
``getrusage(RUSAGE_CHILDREN)``), median and minimum over the repetitions, and the number of
planned jobs (from one more dry run that prints Snakemake's job stats). The baseline is the small
dataset of the same run: target, median wall time large / small ≤ 3 (planning nearly
independent of the motion count; linear planning gives the ratio of the sizes, 100).
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from motiondb.resources import PROJECT_ROOT

TARGET_RATIO = 3.0
SNAKEMAKE = Path(sys.executable).parent / "snakemake"
_FINISHED = re.compile(r"^Finished jobid: \d+ \(Rule: (\w+)\)", re.MULTILINE)


@dataclass(frozen=True)
class Timed:
    """One finished subprocess: wall and CPU seconds (itself and all its waited-for children)."""

    wall_s: float
    cpu_s: float
    returncode: int
    output: str


def unpinned() -> None:
    """Undo ``python -m bench``'s pinning: the workflow runs on every core, as users run it."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, range(os.cpu_count() or 1))


ACCOUNTING = Path(__file__).parent / "accounting"
"""Folder of the ``sitecustomize`` that makes every Python process account for itself."""


def timed(command: Sequence[str], cwd: Path = PROJECT_ROOT, accounts: Path | None = None) -> Timed:
    """Run ``command`` (PYTHONPATH starting with the project root), output captured; with
    ``accounts``, every Python process below it appends its CPU time and peak memory to that
    file (``bench/accounting/sitecustomize.py``)."""
    env = dict(os.environ)
    folders = [str(ACCOUNTING)] if accounts else []
    env["PYTHONPATH"] = os.pathsep.join(
        filter(None, [*folders, str(PROJECT_ROOT), env.get("PYTHONPATH")]))
    if accounts:
        env["MOTIONDB_BENCH_ACCOUNTS"] = str(accounts)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    done = subprocess.run(list(command), cwd=cwd, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, errors="replace")
    wall = time.perf_counter() - began
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return Timed(wall, cpu, done.returncode, done.stdout)


DISTINCT = 50
"""Walks generated for a dataset; larger datasets replicate them (the generator solves each
walk's legs, about 1-2 s of CPU per 8-s walk)."""


def write_walks(out: Path, walks: int, seconds: float, video: bool = False,
                distinct: int = DISTINCT) -> Timed:
    """Write a raw dataset of ``walks`` synthetic walks to ``out`` (``motiondb sample``): at
    most ``distinct`` generated ones, the others copies of their folders under new ids
    (``walk_<n>``, the sample's own numbering; each copy is ingested and fitted as its own
    motion)."""
    command = [sys.executable, "-m", "motiondb", "sample", "--out", str(out), "--walks",
               str(min(walks, distinct)), "--seconds", str(seconds)]
    result = timed(command + ([] if video else ["--no-video"]))
    if result.returncode:
        raise RuntimeError(f"motiondb sample failed:\n{result.output[-2000:]}")
    motions = out / "motions"
    generated = sorted(p for p in motions.iterdir() if p.is_dir())
    for number in range(len(generated), walks):
        shutil.copytree(generated[number % len(generated)], motions / f"walk_{number:05d}")
    return result


def workflow(raw: Path, results: Path, *options: str) -> list[str]:
    """The workflow's command line on ``raw`` into ``results`` (run from the project root)."""
    return [str(SNAKEMAKE), "--snakefile", str(PROJECT_ROOT / "Snakefile"), "-d",
            str(PROJECT_ROOT), *options, "--config", f"raw={raw}", f"results={results}"]


def job_stats(output: str) -> dict[str, int]:
    """Jobs per rule from the "Job stats" table Snakemake prints (empty when there is none);
    the ``total`` row is left out."""
    counts: dict[str, int] = {}
    lines = iter(output.splitlines())
    for line in lines:
        if line.strip() == "Job stats:":
            next(lines, None), next(lines, None)  # header and rule
            for row in lines:
                parts = row.split()
                if len(parts) != 2 or not parts[1].isdigit():
                    break
                if parts[0] != "total":
                    counts[parts[0]] = int(parts[1])
            break
    return counts


def finished_rules(output: str) -> dict[str, int]:
    """Jobs per rule that Snakemake reported finished in ``output``."""
    counts: dict[str, int] = {}
    for rule in _FINISHED.findall(output):
        counts[rule] = counts.get(rule, 0) + 1
    return counts


def dry_run(raw: Path, results: Path) -> Timed:
    """``snakemake -n --quiet`` of the workflow (RuntimeError when it fails)."""
    result = timed(workflow(raw, results, "-n", "--quiet"))
    if result.returncode:
        raise RuntimeError(f"dry run failed:\n{result.output[-2000:]}")
    return result


def planned_jobs(raw: Path, results: Path) -> dict[str, int]:
    """Jobs per rule a run into ``results`` would execute (a dry run printing its job stats)."""
    result = timed(workflow(raw, results, "-n", "--quiet", "rules"))
    if result.returncode:
        raise RuntimeError(f"dry run failed:\n{result.output[-2000:]}")
    return job_stats(result.output)


@dataclass(frozen=True)
class Size:
    """The dry runs of one dataset."""

    motions: int
    jobs: int
    runs: tuple[Timed, ...]

    def median(self, attribute: str) -> float:
        """Median over the repetitions of ``wall_s`` or ``cpu_s``."""
        return statistics.median(getattr(r, attribute) for r in self.runs)

    def least(self, attribute: str) -> float:
        """Minimum over the repetitions of ``wall_s`` or ``cpu_s``."""
        return min(getattr(r, attribute) for r in self.runs)


def measure(root: Path, motions: int, seconds: float, repeats: int) -> Size:
    """Write ``motions`` walks below ``root`` and time ``repeats`` dry runs on them."""
    raw = root / f"raw-{motions}"
    write_walks(raw, motions, seconds)
    jobs = sum(planned_jobs(raw, root / f"results-{motions}-count").values())
    runs = tuple(dry_run(raw, root / f"results-{motions}-{k}") for k in range(repeats))
    return Size(motions, jobs, runs)


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the planning benchmark; print and write the table (``pinning`` is undone)."""
    parser = argparse.ArgumentParser(prog="python -m bench planning",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--small", type=int, default=20, help="motions of the baseline dataset")
    parser.add_argument("--large", type=int, default=2000, help="motions of the large dataset")
    parser.add_argument("--seconds", type=float, default=0.5,
                        help="duration of each walk, s (planning does not read the C3D data)")
    parser.add_argument("--repeats", type=int, default=3, help="dry runs per size")
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "planning.md")
    args = parser.parse_args(list(argv))
    unpinned()
    with tempfile.TemporaryDirectory(prefix="bench-planning-") as tmp:
        sizes = [measure(Path(tmp), n, args.seconds, args.repeats)
                 for n in (args.small, args.large)]
    small, large = sizes
    lines = ["| motions | planned jobs | wall s (median) | wall s (min) | CPU s (median) | "
             "CPU s (min) |", "|--:|--:|--:|--:|--:|--:|"]
    lines += [f"| {s.motions:,} | {s.jobs:,} | {s.median('wall_s'):.2f} | {s.least('wall_s'):.2f} "
              f"| {s.median('cpu_s'):.2f} | {s.least('cpu_s'):.2f} |" for s in sizes]
    ratio = large.median("wall_s") / small.median("wall_s")
    cpu_ratio = large.median("cpu_s") / small.median("cpu_s")
    verdict = "PASS" if ratio <= TARGET_RATIO else "MISS"
    text = "\n".join([
        f"Workflow planning (`snakemake -n --quiet`, fresh results folder, {args.repeats} runs per "
        f"size, walks of {args.seconds:g} s; {pinning} undone, {os.cpu_count()} cores, load "
        f"{os.getloadavg()[0]:.1f})", "", *lines, "",
        f"Ratio {large.motions:,} / {small.motions:,} motions: wall {ratio:.1f}, CPU "
        f"{cpu_ratio:.1f} (motions {large.motions / small.motions:.0f}, planned jobs "
        f"{large.jobs / small.jobs:.0f})",
        f"Target: wall ratio ≤ {TARGET_RATIO:g}: {ratio:.1f}, {verdict}", ""])
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    return 0
