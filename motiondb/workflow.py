"""What the Snakemake workflow needs besides its rules: the configuration as typed values, the
end-of-run summary, and the locks that keep two runs from writing one results folder.

* ``--config`` values: Snakemake reads ``--config 'ik={"calibrate": true}'`` with YAML's base
  loader, so every nested value arrives as text (``'true'``). :func:`coerce_config` turns such
  text into the type the configuration schema asks for, before the schema is checked.
* Locks: every Snakemake process of the workflow holds a shared lock on
  ``.snakemake/motiondb.lock`` in its working directory from parsing until it exits. A process
  that can take that lock exclusively knows that no other run of this checkout is alive, so
  Snakemake's own lock files left by a killed run (``kill -9``, power loss) are stale: they are
  removed (:func:`share_workdir`) instead of refusing every rerun until ``--unlock``. A run that
  executes jobs also holds ``<results>/.motiondb.lock`` exclusively (:func:`hold_results`): a
  second checkout writing the same results folder is refused before any job starts.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from motiondb.errors import MotionDBError

LOCK_NAME = ".motiondb.lock"
_TRUE, _FALSE = {"true", "yes", "on"}, {"false", "no", "off"}


# --- configuration -------------------------------------------------------------------------


def _typed(value: Any, schema: Mapping[str, Any]) -> Any:
    """``value`` converted to what ``schema`` expects when it is text that spells it."""
    kinds = schema.get("type", [])
    kinds = [kinds] if isinstance(kinds, str) else list(kinds)
    if isinstance(value, dict):
        properties = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        return {
            key: _typed(item, properties.get(key, extra if isinstance(extra, Mapping) else {}))
            for key, item in value.items()
        }
    if isinstance(value, list):
        items = schema.get("items", {})
        return [_typed(item, items if isinstance(items, Mapping) else {}) for item in value]
    if not isinstance(value, str) or "string" in kinds or not kinds:
        return value
    text = value.strip()
    if "boolean" in kinds and text.lower() in _TRUE | _FALSE:
        return text.lower() in _TRUE
    if "integer" in kinds:
        try:
            return int(text)
        except ValueError:
            pass
    if "number" in kinds:
        try:
            return float(text)
        except ValueError:
            pass
    if "array" in kinds or "object" in kinds:
        parsed = yaml.safe_load(text)
        if isinstance(parsed, list | dict):
            return _typed(parsed, schema)
    return value


def coerce_config(config: dict[str, Any], schema_path: str | Path) -> None:
    """Convert, in place, text values of ``config`` to the types its schema names (a value
    that spells no such type is left for the schema check to report)."""
    schema = yaml.safe_load(Path(schema_path).read_text(encoding="utf-8"))
    config.update(_typed(dict(config), schema))


def fill_defaults(config: dict[str, Any], defaults: Mapping[str, Any]) -> None:
    """Add, in place, every key of ``defaults`` (``config/config.yaml``, the one place defaults
    live) that ``config`` lacks, at any depth: ``--config 'ik={"calibrate": true}'`` replaces
    the whole ``ik`` section, and keeps the other ``ik`` defaults this way."""
    for key, value in defaults.items():
        if key not in config:
            config[key] = value
        elif isinstance(value, Mapping) and isinstance(config[key], dict) and value:
            fill_defaults(config[key], value)


# --- end of run ----------------------------------------------------------------------------


def run_summary(report_path: str | Path) -> tuple[str, int]:
    """The end-of-run summary of ``reports/run.json`` and the number of failed motions."""
    path = Path(report_path)
    if not path.is_file():
        return "", 0
    report = json.loads(path.read_text(encoding="utf-8"))
    failed = report["failed"]
    motions = sorted({f["motion_id"] for f in failed})
    lines = [f"MotionDB: {report['motions']} motions, {report['ok']} ok, {len(motions)} failed"
             + (f" (every failure: {path.with_name('failures.csv')})" if motions else "")]
    lines += [f"  {f['motion_id']} [{f['stage']}]: {f['error']}" for f in failed[:20]]
    if len(failed) > 20:
        lines.append(f"  ... and {len(failed) - 20} more")
    problems = report.get("metadata_problems", [])
    lines += [f"  metadata: {p}" for p in problems[:10]]
    return "\n".join(lines), len(motions)


def disk_hint(results: str | Path) -> str:
    """A hint when the results folder is full or not writable, else ''."""
    folder = Path(results)
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not os.access(folder, os.W_OK):
        return f"the results folder {results} is not writable"
    free = shutil.disk_usage(folder).free
    if free < 64 * 2**20:
        return f"the disk of the results folder {results} is full ({free / 2**20:.0f} MiB free)"
    return ""


# --- locks ---------------------------------------------------------------------------------


def share_workdir(workdir: str | Path = ".snakemake") -> tuple[int, list[str]]:
    """Hold a shared lock on the workflow's working folder for the life of this process
    (returns its descriptor) after removing Snakemake's lock files when no other process of
    this workflow is alive (returns their names)."""
    folder = Path(workdir)
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    removed = []
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        pass  # another run, dry run or lint of this checkout is alive: its locks are real
    else:
        for lock in sorted((folder / "locks").glob("*.lock")):
            lock.unlink()
            removed.append(lock.name)
    fcntl.flock(fd, fcntl.LOCK_SH)
    return fd, removed


def unwritable(results: str | Path, exc: OSError) -> MotionDBError:
    """The error of a run whose results folder cannot be written."""
    return MotionDBError(f"{results}: cannot write the results folder ({exc.strerror}); give "
                         "the run a writable folder with --config results=...")


def hold_results(results: str | Path, workdir: str | Path) -> int:
    """Hold ``<results>/.motiondb.lock`` exclusively for the life of this process (returns the
    descriptor); MotionDBError naming the other run when one holds it."""
    folder = Path(results)
    path = folder / LOCK_NAME
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise unwritable(folder, exc) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = Path(path).read_text(encoding="utf-8", errors="replace").strip() or "unknown"
        os.close(fd)
        raise MotionDBError(
            f"{folder}: another MotionDB run is writing this results folder ({holder}); wait "
            "for it to finish, or give this run its own folder with --config results=..."
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"pid {os.getpid()}, workflow {Path(workdir).resolve()}\n".encode(), 0)
    return fd
