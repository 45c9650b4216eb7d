"""Scale benchmark: the whole workflow (without video) on N-motion datasets, cold and incremental.

For each ``--motions`` N: a raw dataset of N synthetic walks of ``--seconds`` each (``motiondb
sample --walks N --no-video``; with ``--video`` each walk has its camera video, the figure with
video), then the workflow as a user runs it, ``snakemake --cores C
--config raw=DIR results=RESULTS`` from the project root in a subprocess (the workflow profile
is picked up; ``python -m bench``'s pinning to one core is undone):

- planning: ``snakemake -n --quiet`` on the fresh results folder;
- the cold run: wall seconds, CPU seconds (user + system of every finished child process,
  ``getrusage(RUSAGE_CHILDREN)`` around the subprocess: Snakemake itself and every job), the
  captured seconds (Σ ``duration_s`` of ``tables/motions.parquet``) and the target figure,
  **CPU-s per captured second** (= CPU-h per captured hour), target ≤ 0.3;
- per stage: every Python process of the run (Snakemake and each job) appends its own CPU
  time and peak RSS at exit (``bench/accounting/sitecustomize.py`` on ``PYTHONPATH``); grouped
  by the job's script (``process_stage``): processes, Σ CPU s, the largest peak RSS. The rest
  of the total is what no Python process accounted for (shells);
- output size (files, bytes) of ``tables``, ``index``, ``site`` and ``motions`` below RESULTS;
- incremental work: a dry run with everything up to date, then reruns after (a) one motion's
  tag changed to another speed of the taxonomy in its motion.yaml, (b) one motion's C3D file
  replaced by another motion's (same subject) and (c) nothing changed: wall, CPU and the jobs
  Snakemake reported finished, per rule.

Across the sizes run, each figure is fitted as a·N^b (least squares on logarithms; b = 1 assumed
when one size was run) and projected to a KIT-sized database: 6,701 recordings, 17.21 h of
capture, on 1 core and on 16 cores (CPU / cores: perfect parallelism; and the bound
Σ_stage CPU / min(cores, jobs of the stage), each stage's jobs spread over the cores it can use).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.parquet as pq
import yaml

from bench.planning import (
    Timed,
    dry_run,
    finished_rules,
    planned_jobs,
    timed,
    unpinned,
    workflow,
    write_walks,
)
from motiondb.resources import PROJECT_ROOT

TARGET_CPU_PER_CAPTURED_S = 0.3
KIT_MOTIONS = 6701
KIT_CAPTURED_S = 17.21 * 3600
OUTPUTS = ("tables", "index", "site", "motions")
SPEEDS = ("speed/slow", "speed/medium", "speed/fast")


@dataclass
class Stage:
    """The processes of one stage: how many, Σ CPU s, peak RSS of the largest (MB)."""

    jobs: int = 0
    cpu_s: float = 0.0
    max_rss_mb: float = 0.0


def process_stage(argv: Sequence[str]) -> str:
    """What a process accounts for: the script of a Snakemake job (Snakemake runs a ``script:``
    job as ``python .snakemake/scripts/tmpXXXX.<script>.py``), ``snakemake`` for Snakemake
    itself, else the name of the program (``-c`` for ``python -c``)."""
    program = Path(argv[0]).name if argv else "python"
    if program.startswith("tmp") and program.endswith(".py") and program.count(".") >= 2:
        return program.split(".")[-2]
    return program


def read_accounts(path: Path) -> dict[str, Stage]:
    """The lines of an accounts file (``bench/accounting/sitecustomize.py``) grouped by
    :func:`process_stage` (empty when there is no file)."""
    stages: dict[str, Stage] = {}
    if not path.is_file():
        return stages
    for line in path.read_text(encoding="utf-8").splitlines():
        entry = json.loads(line)
        stage = stages.setdefault(process_stage(entry["argv"]), Stage())
        stage.jobs += 1
        stage.cpu_s += entry["cpu_s"]
        stage.max_rss_mb = max(stage.max_rss_mb, entry["max_rss_mb"])
    return stages


def growth(sizes: Sequence[float], values: Sequence[float]) -> float | None:
    """Exponent b of the least-squares fit of log value = log a + b·log N (None without two
    distinct sizes with positive values)."""
    points = [(math.log(n), math.log(v)) for n, v in zip(sizes, values, strict=True)
              if n > 0 and v > 0]
    if len({x for x, _ in points}) < 2:
        return None
    mean_x = sum(x for x, _ in points) / len(points)
    mean_y = sum(y for _, y in points) / len(points)
    return (sum((x - mean_x) * (y - mean_y) for x, y in points)
            / sum((x - mean_x) ** 2 for x, _ in points))


def project(sizes: Sequence[float], values: Sequence[float], target: float) -> float:
    """``values`` fitted as a·N^b (b = 1 when no fit is possible) and evaluated at ``target``,
    through the geometric mean of the points."""
    points = [(n, v) for n, v in zip(sizes, values, strict=True) if n > 0 and v > 0]
    if not points:
        return 0.0
    slope = growth(sizes, values)
    b = 1.0 if slope is None else slope
    log_a = sum(math.log(v) - b * math.log(n) for n, v in points) / len(points)
    return math.exp(log_a + b * math.log(target))


def output_size(results: Path) -> dict[str, tuple[int, int]]:
    """Files and bytes of each output folder below ``results``."""
    sizes = {}
    for name in OUTPUTS:
        files = [p for p in (results / name).rglob("*") if p.is_file()]
        sizes[name] = (len(files), sum(p.stat().st_size for p in files))
    return sizes


def _retag(raw: Path, motion: str) -> str:
    """Change the speed tag of ``motion`` to another speed; describe the change."""
    path = raw / "motions" / motion / "motion.yaml"
    spec = yaml.safe_load(path.read_text())
    old = next(t for t in spec["tags"] if t in SPEEDS)
    new = SPEEDS[(SPEEDS.index(old) + 1) % len(SPEEDS)]
    spec["tags"] = [new if t == old else t for t in spec["tags"]]
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return f"{motion}: tag {old} → {new}"


def _replace_c3d(raw: Path, motion: str) -> str:
    """Copy over ``motion``'s C3D file that of another motion of the same subject (else of
    any other motion) whose bytes differ (replicated walks share theirs); describe the
    change."""
    def spec(m: str) -> dict:
        return yaml.safe_load((raw / "motions" / m / "motion.yaml").read_text())

    def c3d(m: str) -> Path:
        name = next(f["path"] for f in spec(m)["files"] if f["kind"] == "c3d")
        return raw / "motions" / m / name

    others = sorted(p.name for p in (raw / "motions").iterdir() if p.name != motion)
    subjects = spec(motion)["subjects"]
    own = c3d(motion).read_bytes()
    others = [m for m in others if c3d(m).read_bytes() != own]
    source = next((m for m in others if spec(m)["subjects"] == subjects), others[0])
    shutil.copyfile(c3d(source), c3d(motion))
    return f"{motion}: C3D file replaced by {source}'s"


@dataclass
class Rerun:
    """One incremental run: what changed, its timing, the jobs finished and their stages."""

    name: str
    change: str
    run: Timed
    rules: dict[str, int]
    stages: dict[str, Stage]


@dataclass
class Result:
    """All figures of one dataset size."""

    motions: int
    captured_s: float
    failed: int
    planning: Timed
    planned: dict[str, int]
    cold: Timed
    stages: dict[str, Stage]
    sizes: dict[str, tuple[int, int]]
    up_to_date: Timed
    reruns: list[Rerun] = field(default_factory=list)

    @property
    def cpu_per_captured_s(self) -> float:
        """CPU seconds of the cold run per captured second."""
        return self.cold.cpu_s / self.captured_s


def _run(raw: Path, results: Path, cores: int, log: Path) -> tuple[Timed, dict[str, Stage]]:
    """The workflow as a user runs it, its output written to ``log``; the run and the CPU and
    memory of its processes by stage (accounted in ``log`` with the suffix ``.accounts``)."""
    accounts = log.with_suffix(".accounts")
    accounts.unlink(missing_ok=True)
    done = timed(workflow(raw, results, "--cores", str(cores)), accounts=accounts)
    log.write_text(done.output, encoding="utf-8")
    return done, read_accounts(accounts)


def measure(root: Path, motions: int, seconds: float, cores: int, video: bool = False) -> Result:
    """Write ``motions`` walks below ``root``, run the workflow cold, then the reruns."""
    raw, results = root / "raw", root / "results"
    write_walks(raw, motions, seconds, video=video)
    planning = dry_run(raw, results)
    planned = planned_jobs(raw, results)
    cold, stages = _run(raw, results, cores, root / "cold.log")
    if not (results / "tables" / "motions.parquet").is_file():
        raise RuntimeError(f"the cold run failed (see {root / 'cold.log'}):\n"
                           f"{cold.output[-3000:]}")
    table = pq.read_table(results / "tables" / "motions.parquet",
                          columns=["duration_s", "status"]).to_pydict()
    result = Result(motions, float(sum(table["duration_s"])),
                    sum(s != "ok" for s in table["status"]), planning, planned, cold,
                    stages, output_size(results),
                    dry_run(raw, results))
    first = sorted(p.name for p in (raw / "motions").iterdir())[0]
    for name, change in (("tags", _retag), ("c3d", _replace_c3d), ("nothing", None)):
        what = change(raw, first) if change else "nothing changed"
        done, stages = _run(raw, results, cores, root / f"rerun-{name}.log")
        result.reruns.append(Rerun(name, what, done, finished_rules(done.output), stages))
    return result


def reruns_on(root: Path, cores: int) -> list[str]:
    """The incremental figures on a folder an earlier ``--keep`` run left (``root``: its
    ``raw`` and ``results``), with the code of this checkout: a run that brings the results up
    to date (new code may redo dataset-wide steps), then the dry run and the three reruns (on
    the second motion, so that an earlier run's edits of the first do not repeat); markdown
    lines."""
    raw, results = root / "raw", root / "results"
    catch_up, _ = _run(raw, results, cores, root / "catch-up.log")
    up_to_date = dry_run(raw, results)
    motion = sorted(p.name for p in (raw / "motions").iterdir())[1]
    motions = pq.read_metadata(results / "tables" / "motions.parquet").num_rows
    lines = [f"Incremental runs on {motions:,} motions ({root}), `--cores {cores}`", "",
             "| run | wall s | CPU s | jobs finished | accounted CPU s (largest stages) |",
             "|---|--:|--:|---|---|",
             f"| catch-up with this checkout's code | {catch_up.wall_s:.1f} | "
             f"{catch_up.cpu_s:.1f} | | |",
             f"| dry run, all up to date | {up_to_date.wall_s:.1f} | {up_to_date.cpu_s:.1f} | "
             "none | |"]
    for name, change in (("tags", _retag), ("c3d", _replace_c3d), ("nothing", None)):
        what = change(raw, motion) if change else "nothing changed"
        done, stages = _run(raw, results, cores, root / f"rerun-{name}.log")
        largest = sorted(stages.items(), key=lambda item: -item[1].cpu_s)[:6]
        lines.append(f"| {what} | {done.wall_s:.1f} | {done.cpu_s:.1f} | "
                     f"{_rules(finished_rules(done.output))} | "
                     f"{', '.join(f'{n} {st.cpu_s:.1f}' for n, st in largest)} |")
    return [*lines, ""]


def _mb(size: int) -> str:
    return f"{size / 1e6:,.1f}"


def _rules(counts: dict[str, int]) -> str:
    return ", ".join(f"{rule} {n}" for rule, n in counts.items()) or "none"


def section(r: Result, cores: int) -> list[str]:
    """The markdown lines of one dataset size."""
    lines = [
        f"### {r.motions:,} motions, {r.captured_s:,.0f} captured s "
        f"({r.captured_s / 3600:.2f} h), {r.failed} failed", "",
        f"Planning (`snakemake -n --quiet`, fresh folder): {r.planning.wall_s:.1f} s wall, "
        f"{r.planning.cpu_s:.1f} s CPU; {sum(r.planned.values()):,} jobs planned "
        f"({_rules(r.planned)})", "",
        f"Cold run, `--cores {cores}`: {r.cold.wall_s:,.0f} s wall, {r.cold.cpu_s:,.0f} s CPU "
        f"(exit status {r.cold.returncode}); **{r.cpu_per_captured_s:.2f} CPU-s per captured "
        f"second** (= CPU-h per captured hour; target ≤ {TARGET_CPU_PER_CAPTURED_S:g}: "
        f"{'PASS' if r.cpu_per_captured_s <= TARGET_CPU_PER_CAPTURED_S else 'MISS'}); "
        f"{r.cold.cpu_s / r.motions:.1f} CPU-s per motion", "",
        "| stage (processes) | processes | Σ CPU s | CPU s per motion | CPU share | "
        "peak RSS MB |", "|---|--:|--:|--:|--:|--:|"]
    for name, s in sorted(r.stages.items(), key=lambda item: -item[1].cpu_s):
        lines.append(f"| {name} | {s.jobs:,} | {s.cpu_s:,.1f} | "
                     f"{s.cpu_s / r.motions:.2f} | {s.cpu_s / r.cold.cpu_s:.0%} | "
                     f"{s.max_rss_mb:,.0f} |")
    rest = r.cold.cpu_s - sum(s.cpu_s for s in r.stages.values())
    lines += [f"| rest: processes that are not Python (shells) | | {rest:,.1f} | "
              f"{rest / r.motions:.2f} | {rest / r.cold.cpu_s:.0%} | |", "",
              "| output | files | MB |", "|---|--:|--:|"]
    lines += [f"| {name} | {count:,} | {_mb(size)} |" for name, (count, size) in r.sizes.items()]
    lines += ["", "| incremental run | wall s | CPU s | jobs finished | accounted CPU s |",
              "|---|--:|--:|---|--:|",
              f"| dry run, all up to date | {r.up_to_date.wall_s:.1f} | "
              f"{r.up_to_date.cpu_s:.1f} | none | |"]
    lines += [f"| {x.change} | {x.run.wall_s:.1f} | {x.run.cpu_s:.1f} | {_rules(x.rules)} | "
              f"{sum(s.cpu_s for s in x.stages.values()):.1f} |" for x in r.reruns]
    return [*lines, ""]


def summary(results: list[Result], cores: int) -> list[str]:
    """Growth of each figure with N and the projection to a KIT-sized database."""
    ns = [r.motions for r in results]
    figures: dict[str, list[float]] = {
        "planning wall s": [r.planning.wall_s for r in results],
        "cold wall s": [r.cold.wall_s for r in results],
        "cold CPU s": [r.cold.cpu_s for r in results],
        "output MB": [sum(s for _, s in r.sizes.values()) / 1e6 for r in results],
        **{f"rerun ({x.name}) CPU s": [r.reruns[k].run.cpu_s for r in results]
           for k, x in enumerate(results[0].reruns)}}
    stages = sorted({name for r in results for name in r.stages})
    for name in stages:
        figures[f"{name} CPU s"] = [r.stages.get(name, Stage()).cpu_s for r in results]
        figures[f"{name} jobs"] = [float(r.stages.get(name, Stage()).jobs) for r in results]
    lines = ["### Growth with N and a KIT-sized projection", "",
             f"| figure | {' | '.join(f'N = {n:,}' for n in ns)} | slope b | at N = 6,701 |",
             f"|---|{'--:|' * len(ns)}--:|--:|"]
    for name, values in figures.items():
        slope = growth(ns, values)
        lines.append(f"| {name} | {' | '.join(f'{v:,.1f}' for v in values)} | "
                     f"{'1 (assumed)' if slope is None else f'{slope:.2f}'} | "
                     f"{project(ns, values, KIT_MOTIONS):,.0f} |")
    by_capture = results[-1].cpu_per_captured_s * KIT_CAPTURED_S
    by_count = project(ns, figures["cold CPU s"], KIT_MOTIONS)
    stage_cpu = {n: project(ns, figures[f"{n} CPU s"], KIT_MOTIONS) for n in stages}
    # processes per stage are set by jobs.batches, not by N: the largest size's counts
    stage_jobs = {n: figures[f"{n} jobs"][-1] for n in stages}
    rest = max(by_count - sum(stage_cpu.values()), 0.0)  # processes that are not Python
    lines += ["", f"KIT-sized database ({KIT_MOTIONS:,} recordings, {KIT_CAPTURED_S / 3600:.2f} h "
              f"of capture; the largest size's {results[-1].cpu_per_captured_s:.2f} CPU-s per "
              f"captured second, and the fit in N with walks of "
              f"{results[-1].captured_s / results[-1].motions:.1f} s):", "",
              "| projection | CPU h | 1 core, h | 16 cores, h (CPU / 16) | 16 cores, h "
              "(per stage, ≤ its jobs) |", "|---|--:|--:|--:|--:|"]
    for label, cpu in (("by captured time", by_capture), ("by the fit in N", by_count)):
        scale = cpu / by_count if by_count else 0.0
        bound = scale * (sum(c / min(16.0, max(stage_jobs[n], 1.0))
                             for n, c in stage_cpu.items()) + rest / 16)
        lines.append(f"| {label} | {cpu / 3600:,.1f} | {cpu / 3600:,.1f} | "
                     f"{cpu / 16 / 3600:,.2f} | {bound / 3600:,.2f} |")
    jobs = ", ".join(f"{n} {stage_jobs[n]:,.0f}" for n in stages)
    lines += ["", f"Processes per stage (those of the largest size; `jobs.batches` sets them, "
              f"not N): {jobs}. The 16-core figures assume perfect parallelism (no waiting "
              "between stages, no I/O contention); the last column lets each stage use at most "
              f"as many cores as it has processes. Measured with `--cores {cores}`.", ""]
    return lines


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the scale benchmark; print and write the report (``pinning`` is undone)."""
    parser = argparse.ArgumentParser(prog="python -m bench scale",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--motions", type=int, nargs="+", default=[100], help="dataset sizes")
    parser.add_argument("--seconds", type=float, default=8.0,
                        help="duration of each walk, s (KIT averages 9.2 s per recording)")
    parser.add_argument("--cores", type=int, default=2, help="snakemake --cores")
    parser.add_argument("--keep", type=Path, help="keep the datasets and results in this folder")
    parser.add_argument("--out", type=Path, default=PROJECT_ROOT / "results" / "bench" / "scale.md")
    parser.add_argument("--video", action="store_true",
                        help="walks with their camera video (the figure with video)")
    parser.add_argument("--reruns-on", type=Path, metavar="FOLDER",
                        help="only the incremental runs, on FOLDER/raw and FOLDER/results "
                             "that an earlier run with --keep left (e.g. KEEP/n10000)")
    args = parser.parse_args(list(argv))
    unpinned()
    if args.reruns_on:
        text = "\n".join(reruns_on(args.reruns_on, args.cores))
        print(text)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
        return 0
    results = []
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        base = args.keep or Path(tmp)
        for n in sorted(args.motions):
            folder = base / f"n{n}"
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir(parents=True)
            results.append(measure(folder, n, args.seconds, args.cores, args.video))
            print("\n".join(section(results[-1], args.cores)), flush=True)
    text = "\n".join([
        f"## Workflow at scale, {'with' if args.video else 'without'} video (walks of "
        f"{args.seconds:g} s, `--cores "
        f"{args.cores}`, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f} at the end; "
        f"{pinning} undone)", "",
        *(line for r in results for line in section(r, args.cores)),
        *summary(results, args.cores)])
    print("\n".join(summary(results, args.cores)))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    return 0
