"""Pure helpers of the scale and planning benchmarks: benchmark files, growth fit, output."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from bench.planning import finished_rules, job_stats
from bench.scale import growth, project, read_benchmarks

HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"


def _tsv(path: Path, *rows: tuple[float | str, float | str, float | str]) -> None:
    """A benchmark file with rows of (s, max_rss, cpu_time)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + "".join(f"{s}\t0:00:01\t{rss}\t1\t1\t1\t0\t0\t50\t{cpu}\n"
                                     for s, rss, cpu in rows))


def test_benchmarks_grouped_by_stage(tmp_path: Path) -> None:
    _tsv(tmp_path / "reconstruct" / "walk_00000.tsv", (2.0, 300.0, 1.5))
    _tsv(tmp_path / "reconstruct" / "b007.tsv", (3.0, 400.0, 2.5))
    _tsv(tmp_path / "video" / "sub" / "walk_00000.tsv", (1.0, "NA", "NA"))
    _tsv(tmp_path / "site.tsv", (4.0, 500.0, 3.0), (6.0, 700.0, 5.0))
    stages = read_benchmarks(tmp_path)
    assert sorted(stages) == ["reconstruct", "site", "video"]
    reconstruct = stages["reconstruct"]
    assert (reconstruct.jobs, reconstruct.wall_s, reconstruct.cpu_s) == (2, 5.0, 4.0)
    assert reconstruct.max_rss_mb == 400.0
    assert (stages["video"].jobs, stages["video"].cpu_s, stages["video"].max_rss_mb) == (1, 0, 0)
    site = stages["site"]  # repeats: every row counts, one job
    assert (site.jobs, site.wall_s, site.cpu_s, site.max_rss_mb) == (1, 10.0, 8.0, 700.0)


def test_benchmarks_newer_than(tmp_path: Path) -> None:
    _tsv(tmp_path / "analysis" / "old.tsv", (1.0, 1.0, 1.0))
    _tsv(tmp_path / "analysis" / "new.tsv", (2.0, 1.0, 2.0))
    os.utime(tmp_path / "analysis" / "old.tsv", (1000.0, 1000.0))
    stages = read_benchmarks(tmp_path, newer_than=2000.0)
    assert (stages["analysis"].jobs, stages["analysis"].cpu_s) == (1, 2.0)
    assert read_benchmarks(tmp_path / "missing") == {}


def test_growth_and_projection() -> None:
    sizes = [100, 1000, 10_000]
    assert growth(sizes, [3.0 * n for n in sizes]) == pytest.approx(1.0)
    assert growth(sizes, [5.0, 5.0, 5.0]) == pytest.approx(0.0)
    assert growth(sizes, [2.0 * n**0.5 for n in sizes]) == pytest.approx(0.5)
    assert growth([100], [7.0]) is None
    assert growth([100, 1000], [0.0, 4.0]) is None  # one usable point
    assert project(sizes, [2.0 * n**0.5 for n in sizes], 6701) == pytest.approx(2 * 6701**0.5)
    assert project([100], [50.0], 6701) == pytest.approx(3350.5)  # linear when one size
    assert project([100], [0.0], 6701) == 0.0


def test_snakemake_output_parsed() -> None:
    output = """Building DAG of jobs...
Job stats:
job                   count
------------------  -------
ingest_motion            20
site                      1
total                    21

Select jobs to execute...
[Tue Dec 22 00:02:51 2026]
Finished jobid: 17 (Rule: ingest_motion)
1 of 21 steps (5%) done
Finished jobid: 18 (Rule: ingest_motion)
Finished jobid: 0 (Rule: site)
"""
    assert job_stats(output) == {"ingest_motion": 20, "site": 1}
    assert job_stats("Nothing to be done (all requested files are present and up to date).") == {}
    assert finished_rules(output) == {"ingest_motion": 2, "site": 1}
