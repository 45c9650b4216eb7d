"""Shared fixtures: the reference data folder (tests skip cleanly without it)."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from motiondb.resources import PROJECT_ROOT, SHARED_DATA


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ../shared/data; skips the test when the reference data is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data not found at {SHARED_DATA}")
    return SHARED_DATA


def _snakemake_command() -> list[str]:
    """The workflow's command line (the environment's Snakemake), without Snakemake's lock of
    the working folder: the test session runs several workflows in this checkout at once, each
    into its own results folder (which MotionDB's own lock guards), and a run that ends removes
    the lock folder of all (Snakemake's unlock deletes .snakemake/locks/), so another run that
    is about to lock fails."""
    return [str(Path(sys.executable).parent / "snakemake"), "--nolock"]


def snakemake(*args: str, cwd: Path | None = None,
              env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run the project's workflow with extra arguments (and extra environment variables);
    returns the finished process."""
    with project_files():
        return subprocess.run([*_snakemake_command(), *args], cwd=cwd or PROJECT_ROOT,
                              capture_output=True, text=True, env={**os.environ, **(env or {})})


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Modules that need the default workflow's results run last, so that the workflow
    (started in the background before the first test) runs beside the other tests."""
    late = {item.path for item in items if "workflow_results" in item.fixturenames}
    items.sort(key=lambda item: item.path in late)  # stable: each module stays in one piece


def _session_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder that every process of the test session shares (pytest-xdist's workers
    each have a folder below it)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session", autouse=True)
def _start_workflow(request: pytest.FixtureRequest,
                    tmp_path_factory: pytest.TempPathFactory) -> None:
    """Start the default workflow (the bundled sample) in the background, once per test
    session, when a collected test needs it."""
    if not any("workflow_results" in item.fixturenames for item in request.session.items):
        return
    folder = _session_folder(tmp_path_factory)
    try:
        (folder / "workflow").mkdir()  # the first process of the session starts it
    except FileExistsError:
        return
    session = os.getppid() if os.environ.get("PYTEST_XDIST_WORKER") else os.getpid()
    command = [*_snakemake_command(), "--config", f"results={folder / 'workflow'}"]
    subprocess.Popen([sys.executable, str(Path(__file__).with_name("watchdog.py")), str(session),
                      str(folder / "workflow.status"), str(folder / "workflow.log"), *command],
                     cwd=PROJECT_ROOT, start_new_session=True)


@pytest.fixture(scope="session")
def workflow_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Results folder of the default workflow (the bundled sample), run once per session."""
    folder = _session_folder(tmp_path_factory)
    status, deadline = folder / "workflow.status", time.monotonic() + 3600.0
    while not status.is_file():
        assert time.monotonic() < deadline, (folder / "workflow.log").read_text()[-6000:]
        time.sleep(0.5)
    assert status.read_text() == "0", (folder / "workflow.log").read_text()[-6000:]
    return folder / "workflow"


_editing = False  # this process holds the checkout's files exclusively


@contextmanager
def project_files(mode: int = fcntl.LOCK_SH) -> Iterator[None]:
    """Hold the checkout's files while a workflow reads them (shared) or while a test edits one
    (``fcntl.LOCK_EX``), across the processes of the test session (pytest-xdist's workers)."""
    global _editing
    if _editing:  # this process edits them: its own workflow runs read the edit
        yield
        return
    lock = PROJECT_ROOT / ".snakemake" / "tests.lock"
    lock.parent.mkdir(exist_ok=True)
    with open(lock, "a") as handle:
        fcntl.flock(handle, mode)
        _editing = mode == fcntl.LOCK_EX
        try:
            yield
        finally:
            _editing = False


@pytest.fixture(scope="session")
def sample_dataset(workflow_results: Path) -> Path:
    """The bundled sample raw dataset (with its ground truth): the one the session's workflow
    generated (read it, never write into it)."""
    return workflow_results / "sample"
