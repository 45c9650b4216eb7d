"""The hostile lab of issue 14 and the tools to run it: shared by tests/test_failures.py and
the fault-injection benchmark (bench/faults.py)."""

from __future__ import annotations

import fcntl
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml

from motiondb.formats.c3d import read_c3d
from motiondb.formats.c3d_writer import write_c3d
from motiondb.layout import Layout
from motiondb.resources import PROJECT_ROOT
from motiondb.sample.writer import SUBJECTS, write_scale_sample

FAILED = {"walk_00001": "ingest", "walk_00002": "reconstruct", "walk_00003": "describe"}
"""The motions of the hostile lab that fail, and the stage they fail in."""


def edit_motion(motion: Path, change: Callable[[dict], object]) -> None:
    """Apply ``change`` to a motion's metadata (motion.yaml)."""
    path = motion / "motion.yaml"
    doc = yaml.safe_load(path.read_text())
    change(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def hostile_lab(raw: Path) -> None:
    """Five short walks: one fine, a truncated C3D, a C3D without a single usable marker, a
    comment that names the subject, and a capture marked internal (only the first has a
    video)."""
    write_scale_sample(raw, 5, seconds=0.5)
    motions = raw / "motions"
    for motion in sorted(motions.iterdir())[1:]:
        for video in motion.glob("*.mp4"):
            video.unlink()
        edit_motion(motion, lambda d: d.update(
            files=[f for f in d["files"] if f["kind"] != "video"]))
    c3d = motions / "walk_00001" / "walk_00001.c3d"
    c3d.write_bytes(c3d.read_bytes()[:1500])
    blank = motions / "walk_00002" / "walk_00002.c3d"
    recording = read_c3d(blank)
    write_c3d(blank, rate_hz=recording.rate_hz, labels=list(recording.labels),
              points_m=np.full_like(recording.markers, np.nan))

    def name_the_subject(doc: dict) -> None:
        private = SUBJECTS[doc["subjects"][0]["id"]]["private"]
        doc["comment"] = f"Walk of {private['name'].upper()}."

    edit_motion(motions / "walk_00003", name_the_subject)
    edit_motion(motions / "walk_00004", lambda d: [f.update(visibility="internal")
                                            for f in d["files"] if f["kind"] == "c3d"])


def checkout(dest: Path) -> Path:
    """A second checkout of the workflow (its own working folder and Snakemake state)."""
    for part in ("Snakefile", "environment.yml", "rules", "scripts", "config", "profiles",
                 "taxonomy", "site/templates", "site/static", "site/node_modules/three/build"):
        source = PROJECT_ROOT / part
        copy = shutil.copytree if source.is_dir() else shutil.copyfile
        (dest / part).parent.mkdir(parents=True, exist_ok=True)
        copy(source, dest / part)
    return dest


BATCHES = 2  # batches of the hostile lab's runs: fewer jobs for its five short motions


def workflow_command(raw: Path, results: Path, lock: bool = False) -> list[str]:
    """The workflow on the hostile lab, calibration switched on from the command line; without
    Snakemake's lock of the working folder unless ``lock`` (see conftest._snakemake_command)."""
    return [str(Path(sys.executable).parent / "snakemake"), *([] if lock else ["--nolock"]),
            "--config", f"raw={raw}", f"results={results}", 'ik={"calibrate": true}',
            f"jobs={{batches: {BATCHES}}}"]


def held(path: Path) -> bool:
    """Whether another process holds an exclusive flock on ``path``."""
    if not path.exists():
        return False
    with open(path) as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
    return False


def wait_for(condition: Callable[[], bool], seconds: float = 300.0) -> None:
    """Wait until ``condition()`` holds (AssertionError after ``seconds``)."""
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def published(results: Path) -> dict[str, bytes]:
    """The bytes of every published output of a results folder (the index aside: its bytes
    differ between builds, compare :func:`motiondb.db.index.contents`), by relative path: the
    tables and their parts, the site, the MMM files and the reports (the privacy gate's and the
    tables' local states aside: they name local paths and times, like the manifests)."""
    layout = Layout(results)
    local = {layout.privacy_state, layout.tables_state}
    files = [*(results / "tables").rglob("*.parquet"), *(results / "site").rglob("*"),
             *(results / "motions").glob("*/motion.xml"), *(results / "reports").glob("*")]
    return {p.relative_to(results).as_posix(): p.read_bytes() for p in files
            if p.is_file() and p not in local}


