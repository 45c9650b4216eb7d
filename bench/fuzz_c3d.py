"""C3D fuzzing benchmark: ``--cases`` mutants (default 10,000) of the reference C3D files and of a
file the project's writer makes, each read by a worker process under a time and a memory limit.

The mutation engine, the worker pool and the outcome classes are those of the test suite's short
run (``tests/fuzzing.py``): every mutant is read by :func:`motiondb.formats.c3d.parse_c3d` and,
when it loads, checked for consistency and rendered as ``inspect`` JSON (strict) and text. Prints
and writes the counts per outcome, the failure sites with an example recipe each (all failing
recipes also go to ``--failures`` as JSON, ready to become fixtures under ``tests/data/fuzz/``),
the wall time, the read time per case and the machine's load average. Exits 1 when anything failed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from motiondb.resources import PROJECT_ROOT, SHARED_DATA
from tests.fuzzing import (
    FAILURES,
    MEMORY_MB,
    OUTCOMES,
    TIMEOUT_S,
    Result,
    Source,
    campaign,
    failure_sites,
    run_cases,
    shared_sources,
    tally,
    writer_source,
)

SEED = 1


def _failure_recipes(results: list[Result], sources: dict[str, Path]) -> list[dict]:
    digests = {name: hashlib.sha256(path.read_bytes()).hexdigest()
               for name, path in sources.items() if name != "writer"}
    return [
        {"source": r.case.source, **({"sha256": digests[r.case.source]}
                                     if r.case.source in digests else {}),
         "ops": list(r.case.ops), "outcome": r.outcome, "site": r.site, "message": r.message}
        for r in results
        if r.outcome in FAILURES
    ]


def _report(results: list[Result], args: argparse.Namespace, sources: dict[str, Path],
            wall_s: float, loads: tuple[tuple[float, ...], tuple[float, ...]],
            pinning: str) -> list[str]:
    counts = tally(results)
    seconds = [r.seconds for r in results if r.outcome not in ("hang", "died")]
    slowest = max(results, key=lambda r: r.seconds)
    shared = len(sources) - 1
    lines = [
        "# C3D fuzzing benchmark",
        "",
        f"{len(results)} mutants (seed {args.seed}) of {shared} reference C3D files"
        f"{'' if shared else ' (no ../shared/data: none)'} and the project writer's file; "
        f"{args.workers} worker process(es) ({pinning}), {args.timeout:g} s and "
        f"{args.memory_mb} MB address space per case.",
        "",
        "| outcome | cases |",
        "|---|--:|",
        *(f"| {outcome} | {counts[outcome]} |" for outcome in OUTCOMES),
        "",
        f"Wall time {wall_s:.1f} s ({len(results) / wall_s:.0f} cases/s); read + inspect per "
        f"case: median {1e3 * statistics.median(seconds):.1f} ms, slowest "
        f"{1e3 * slowest.seconds:.0f} ms ({slowest.case.source}). Load average (1, 5, 15 min) "
        f"before {', '.join(f'{v:.2f}' for v in loads[0])}, after "
        f"{', '.join(f'{v:.2f}' for v in loads[1])}; {os.cpu_count()} CPUs.",
        "",
    ]
    sites = failure_sites(results)
    if not sites:
        return [*lines, "No crash, hang, memory blow-up, unclear rejection or bad result."]
    lines += ["| cases | outcome | site | example: source, operations |", "|--:|---|---|---|"]
    for (outcome, site), found in sites.items():
        example = found[0]
        lines.append(f"| {len(found)} | {outcome} | {site} | {example.case.source}: "
                     f"`{json.dumps(example.case.ops)[:300]}` |")
    return [*lines, "", f"Every failing recipe: {args.failures}"]


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the fuzzing benchmark; print and write the figures."""
    parser = argparse.ArgumentParser(prog="python -m bench fuzz_c3d",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)),
                        help="worker processes (default: the CPUs this process may use)")
    parser.add_argument("--timeout", type=float, default=TIMEOUT_S, help="seconds per case")
    parser.add_argument("--memory-mb", type=int, default=MEMORY_MB,
                        help="address-space limit of a worker (RLIMIT_AS), MB")
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "fuzz_c3d.md")
    parser.add_argument("--failures", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "fuzz_c3d_failures.json")
    args = parser.parse_args(list(argv))
    with tempfile.TemporaryDirectory(prefix="bench-fuzz-") as tmp:
        written = Path(tmp) / "writer.c3d"
        written.write_bytes(writer_source())
        sources = {"writer": written}
        if SHARED_DATA.is_dir():
            sources |= shared_sources(SHARED_DATA / "c3d")
        cases = campaign([Source.of(name, path.read_bytes()) for name, path in sources.items()],
                         args.cases, args.seed)
        before, started = os.getloadavg(), time.monotonic()
        results = run_cases(cases, sources, workers=args.workers, timeout_s=args.timeout,
                            memory_mb=args.memory_mb)
        wall_s, after = time.monotonic() - started, os.getloadavg()
        recipes = _failure_recipes(results, sources)
    text = "\n".join(_report(results, args, sources, wall_s, (before, after), pinning)) + "\n"
    print(text, end="")
    for path in (args.out, args.failures):
        path.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    args.failures.write_text(json.dumps(recipes, indent=1) + "\n", encoding="utf-8")
    return 1 if recipes else 0
