"""Shared fixtures: the reference data folder (tests skip cleanly without it)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from motiondb.resources import SHARED_DATA


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ../shared/data; skips the test when the reference data is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data not found at {SHARED_DATA}")
    return SHARED_DATA


def snakemake(*args: str, cwd: Path | None = None,
              env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run the project's workflow with extra arguments (and extra environment variables);
    returns the finished process."""
    from motiondb.resources import PROJECT_ROOT

    command = [str(Path(sys.executable).parent / "snakemake"), *args]
    return subprocess.run(command, cwd=cwd or PROJECT_ROOT, capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


@pytest.fixture(scope="session")
def workflow_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Results folder of the default workflow (the bundled sample), run once per session."""
    results = tmp_path_factory.mktemp("results")
    run = snakemake("--config", f"results={results}")
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return results


@pytest.fixture(scope="session")
def sample_dataset(workflow_results: Path) -> Path:
    """The bundled sample raw dataset (with its ground truth): the one the session's workflow
    generated (read it, never write into it)."""
    return workflow_results / "sample"
