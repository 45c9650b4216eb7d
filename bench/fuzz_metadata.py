"""Raw-metadata fuzzing benchmark: ``--cases`` mutants (default 10,000) of the sample raw
dataset's metadata, each loaded by a worker process under a time and a memory limit.

The mutations, the worker pool and the outcome classes are those of the test suite's short run
(``tests/metadata_fuzzing.py``): YAML bombs, recursive aliases, deep nesting, wrong types, huge
numbers, path traversal, links leaving the raw folder or crossing between motions, FIFOs and
folders for files, names and ids that are not ids, case collisions, bytes that are not UTF-8,
duplicate keys, unknown fields, YAML tags, merge keys, oversized files, removed fields. Prints and
writes the counts per outcome and per mutation, the failures (case, seed and mutations each; all
of them also as JSON in ``--failures``), the wall time, the load time per case and the load
average. Exits 1 when anything failed.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from motiondb.resources import PROJECT_ROOT
from motiondb.sample.writer import write_sample
from tests.metadata_fuzzing import (
    MEMORY_MB,
    OUTCOMES,
    TIMEOUT_S,
    Result,
    by_mutator,
    campaign,
    failures,
    make_base,
    run_cases,
    tally,
)

SEED = 1


def _report(results: list[Result], args: argparse.Namespace, source: str, wall_s: float,
            loads: tuple[tuple[float, ...], tuple[float, ...]], pinning: str) -> list[str]:
    counts = tally(results)
    seconds = [r.seconds for r in results if r.outcome not in ("hang", "died")]
    slowest = max(results, key=lambda r: r.seconds)
    lines = [
        "# Raw-metadata fuzzing benchmark",
        "",
        f"{len(results)} mutants (seed {args.seed}) of the metadata of {source}; "
        f"{args.workers} worker process(es) ({pinning}), {args.timeout:g} s and "
        f"{args.memory_mb} MB address space per case.",
        "",
        "| outcome | cases |",
        "|---|--:|",
        *(f"| {outcome} | {counts[outcome]} |" for outcome in OUTCOMES),
        "",
        f"Wall time {wall_s:.1f} s ({len(results) / wall_s:.1f} cases/s); the loader's whole "
        f"surface per case: median {1e3 * statistics.median(seconds):.0f} ms, slowest "
        f"{1e3 * slowest.seconds:.0f} ms ({'; '.join(slowest.mutations)[:120]}). Load average "
        f"(1, 5, 15 min) before {', '.join(f'{v:.2f}' for v in loads[0])}, after "
        f"{', '.join(f'{v:.2f}' for v in loads[1])}; {os.cpu_count()} CPUs.",
        "",
        "| mutation | " + " | ".join(OUTCOMES) + " |",
        "|---|" + "--:|" * len(OUTCOMES),
        *(f"| {name} | " + " | ".join(str(found[o]) for o in OUTCOMES) + " |"
          for name, found in by_mutator(results).items()),
        "",
    ]
    failed = failures(results)
    if not failed:
        return [*lines, "No crash, hang, memory blow-up, escape or unclear rejection."]
    lines += ["| case | seed | outcome | detail | mutations |", "|--:|--:|---|---|---|"]
    lines += [f"| {r.case.id} | {r.case.seed} | {r.outcome} | {r.site or r.detail[:120]} | "
              f"{'; '.join(r.mutations)[:200]} |" for r in failed[:50]]
    return [*lines, "", f"Every failure: {args.failures}"]


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the fuzzing benchmark; print and write the figures."""
    parser = argparse.ArgumentParser(prog="python -m bench fuzz_metadata",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--raw", type=Path,
                        help="raw dataset whose metadata is mutated (default: a fresh sample)")
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)),
                        help="worker processes (default: the CPUs this process may use)")
    parser.add_argument("--timeout", type=float, default=TIMEOUT_S, help="seconds per case")
    parser.add_argument("--memory-mb", type=int, default=MEMORY_MB,
                        help="address-space limit of a worker (RLIMIT_AS), MB")
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "fuzz_metadata.md")
    parser.add_argument("--failures", type=Path, default=PROJECT_ROOT / "results" / "bench"
                        / "fuzz_metadata_failures.json")
    args = parser.parse_args(list(argv))
    with tempfile.TemporaryDirectory(prefix="bench-fuzz-metadata-") as tmp:
        raw = args.raw or Path(tmp) / "sample"
        if args.raw is None:
            write_sample(raw)
        base = make_base(raw, Path(tmp) / "base")
        (Path(tmp) / "work").mkdir()
        before, started = os.getloadavg(), time.monotonic()
        results = run_cases(campaign(args.cases, args.seed), base, Path(tmp) / "work",
                            workers=args.workers, timeout_s=args.timeout,
                            memory_mb=args.memory_mb)
        wall_s, after = time.monotonic() - started, os.getloadavg()
    source = str(args.raw) if args.raw else "the bundled sample (write_sample)"
    text = "\n".join(_report(results, args, source, wall_s, (before, after), pinning)) + "\n"
    print(text, end="")
    failed = [{"case": r.case.id, "seed": r.case.seed, "outcome": r.outcome, "site": r.site,
               "detail": r.detail, "mutations": list(r.mutations)} for r in failures(results)]
    for path in (args.out, args.failures):
        path.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    args.failures.write_text(json.dumps(failed, indent=1) + "\n", encoding="utf-8")
    return 1 if failed else 0
