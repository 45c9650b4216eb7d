"""Pure helpers of the scale and planning benchmarks: benchmark files, growth fit, output."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from bench.planning import finished_rules, job_stats, timed
from bench.scale import growth, process_stage, project, read_accounts


def test_every_python_process_accounts_for_itself(tmp_path: Path) -> None:
    """A job script and a child Python process each append their own line; the total of the
    run (getrusage of the children) is at least their sum."""
    script = tmp_path / ".snakemake" / "scripts" / "tmp1a2b3c.reconstruct.py"
    script.parent.mkdir(parents=True)
    script.write_text("import subprocess, sys\n"
                      "x = sum(i * i for i in range(3_000_000))\n"
                      "subprocess.run([sys.executable, '-c', 'b = bytearray(50 * 2**20)'],"
                      " check=True)\n")
    accounts = tmp_path / "run.accounts"
    done = timed([sys.executable, str(script)], cwd=tmp_path, accounts=accounts)
    assert done.returncode == 0, done.output
    stages = read_accounts(accounts)
    assert sorted(stages) == ["-c", "reconstruct"]
    assert stages["reconstruct"].jobs == stages["-c"].jobs == 1
    assert stages["reconstruct"].cpu_s > 0.05
    assert stages["-c"].max_rss_mb > 50 > stages["reconstruct"].max_rss_mb
    assert sum(s.cpu_s for s in stages.values()) <= done.cpu_s + 0.01
    assert read_accounts(tmp_path / "missing") == {}


def test_processes_grouped_by_stage(tmp_path: Path) -> None:
    accounts = tmp_path / "run.accounts"
    lines = [(["/venv/bin/snakemake", "--cores", "2"], 4.0, 300.0),
             ([".snakemake/scripts/tmpx1.analysis.py"], 1.5, 400.0),
             ([".snakemake/scripts/tmpy2.analysis.py"], 2.5, 420.0),
             (["/usr/lib/x.py"], 0.5, 10.0)]
    accounts.write_text("".join(json.dumps({"argv": a, "cpu_s": c, "max_rss_mb": m}) + "\n"
                                for a, c, m in lines))
    stages = read_accounts(accounts)
    assert sorted(stages) == ["analysis", "snakemake", "x.py"]
    analysis = stages["analysis"]
    assert (analysis.jobs, analysis.cpu_s, analysis.max_rss_mb) == (2, 4.0, 420.0)
    assert process_stage([]) == "python"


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
