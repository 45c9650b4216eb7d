"""Release benchmark: time and size of building and verifying the release archives.

Builds the release of an existing workflow results folder (default ``results/``, the bundled
sample after ``make run``) twice into temporary folders with :mod:`motiondb.release.archive` and
times each stage in CPU seconds of this process (pinned to one core by ``bench.__main__``): planning
(hashing every file, the generated documents), the private-value scan, writing the archives
(tar + gzip), and :func:`motiondb.release.verify.verify_path` (checksums, safe unpacking, manifests,
schemas). Reports the content and archive sizes and whether the two builds are byte-identical.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from motiondb.privacy import load_gate
from motiondb.release.archive import DEFAULT_PART_MAX_MB, check_private, plan_release, write_release
from motiondb.release.verify import verify_path
from motiondb.resources import PROJECT_ROOT

T = TypeVar("T")


def _timed(function: Callable[[], T]) -> tuple[T, float]:
    began = time.process_time()
    value = function()
    return value, time.process_time() - began


def _build(results: Path, raw: Path, out: Path, cap: float) -> tuple[dict, dict[str, float]]:
    release, plan_s = _timed(lambda: plan_release(results, raw, part_max_mb=cap))
    _, scan_s = _timed(lambda: check_private(release, load_gate(raw / "subjects")))
    index, write_s = _timed(lambda: write_release(release, out))
    return index, {"plan": plan_s, "private scan": scan_s, "write": write_s}


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the release benchmark; print the figures and write them to a file."""
    parser = argparse.ArgumentParser(
        prog="python -m bench release", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--results", type=Path, default=PROJECT_ROOT / "results")
    parser.add_argument("--raw", type=Path, help="raw dataset (default: <results>/sample)")
    parser.add_argument("--part-max-mb", type=float, default=DEFAULT_PART_MAX_MB)
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "release.md")
    args = parser.parse_args(list(argv))
    raw = args.raw or args.results / "sample"
    with tempfile.TemporaryDirectory(prefix="bench-release-") as tmp:
        first, times = _build(args.results, raw, Path(tmp) / "a", args.part_max_mb)
        second, _ = _build(args.results, raw, Path(tmp) / "b", args.part_max_mb)
        names = sorted(p.name for p in (Path(tmp) / "a").iterdir())
        identical = names == sorted(p.name for p in (Path(tmp) / "b").iterdir()) and all(
            (Path(tmp) / "a" / n).read_bytes() == (Path(tmp) / "b" / n).read_bytes()
            for n in names
        )
        report, times["verify"] = _timed(lambda: verify_path(Path(tmp) / "a"))
    content = sum(a["content_bytes"] for a in first["archives"]) / 1e6
    packed = sum(a["bytes"] for a in first["archives"]) / 1e6
    lines = [
        "# Release benchmark",
        "",
        f"{first['name']} {first['version']} from {args.results}; CPU seconds, one process "
        f"({pinning}).",
        "",
        "| archive | files | content (MB) | archive (MB) |",
        "|---|--:|--:|--:|",
        *(f"| {a['file']} | {a['files']} | {a['content_bytes'] / 1e6:.1f} | "
          f"{a['bytes'] / 1e6:.1f} |" for a in first["archives"]),
        "",
        "| stage | CPU s | MB/s of content |",
        "|---|--:|--:|",
        *(f"| {stage} | {s:.2f} | {content / s if s else float('inf'):.1f} |"
          for stage, s in times.items()),
        "",
        f"Content {content:.1f} MB → archives {packed:.1f} MB ({packed / content:.0%}); "
        f"two builds byte-identical: {'yes' if identical else 'NO'}; verify: "
        f"{'ok' if report.ok else 'PROBLEMS'}; index equal: {first == second}.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0 if identical and report.ok else 1
