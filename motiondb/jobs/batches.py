"""Motions in batches: each per-motion stage runs as one job per batch of motions.

A job per motion pays a process start-up (imports, compiled kernels, the Snakemake script
wrapper) of seconds for well under a second of work; a batch job pays it once for all its
motions. Motions go into batches by a hash of their id (:func:`batch_of`), so adding or removing
a motion changes only its own batch, and a batch's members do not depend on the other motions.

Within a batch job each motion's stage stays its own unit of work: it runs guarded (a failure
is that motion's record, :mod:`motiondb.stage`), and it is skipped when its fingerprint (the
checksums of what it reads, its options and MotionDB's version) equals the one its last run
recorded in the motion's key file and the files that run wrote are still there. Editing one
motion reruns its batch's jobs; they redo that motion and reuse the others.

A job's declared output is its batch record (``batches/<stage>/<batch>.json``): each motion's
status, fingerprint and the SHA-256 of every file its stage wrote. The next stage and the
tables read the records, never the motion folders' listing.

A job's raw inputs are not declared to the workflow file by file: planning writes a batch's
trigger file (:func:`update_trigger`, ``batches/triggers/<stage>/<batch>.json``: what it saw of
each motion's raw files) when that changed, and the job names the trigger as its input.
Snakemake matches every declared input against every rule's outputs; at 10,000 motions its
30,000 raw inputs were most of the plan's time.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from motiondb import __version__
from motiondb.files import sha256, write_atomic
from motiondb.layout import DERIVED_PREFIX, RAW_PREFIX, Layout
from motiondb.stage import DISK_ERRNOS

RECORD_FORMAT = 1


def batch_of(motion_id: str, count: int) -> str:
    """The batch of a motion among ``count`` batches: ``b`` and the id's CRC-32 modulo
    ``count``, zero-padded to the width of ``count - 1``."""
    if count < 1:
        raise ValueError(f"the number of batches must be at least 1, not {count}")
    width = len(str(count - 1))
    return f"b{zlib.crc32(motion_id.encode('utf-8')) % count:0{width}d}"


def batches(motion_ids: Iterable[str], count: int) -> dict[str, tuple[str, ...]]:
    """The non-empty batches of ``motion_ids`` (batch -> its motions, both sorted)."""
    members: dict[str, list[str]] = {}
    for motion_id in sorted(set(motion_ids)):
        members.setdefault(batch_of(motion_id, count), []).append(motion_id)
    return {batch: tuple(members[batch]) for batch in sorted(members)}


def fingerprint(stage: str, *parts: Any) -> str:
    """SHA-256 of a stage's inputs: ``parts`` as JSON (checksums, options) with MotionDB's
    version, so a new version redoes every motion."""
    text = json.dumps([stage, __version__, parts], sort_keys=True, default=_plain,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _plain(value: Any) -> Any:
    """JSON form of options dataclasses and paths."""
    if hasattr(value, "__dataclass_fields__"):
        return asdict(value)
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    raise TypeError(f"cannot fingerprint {type(value).__name__}")


def update_trigger(path: str | Path, entries: Mapping[str, Any],
                   formats: Mapping[str, int]) -> bool:
    """Write a batch's trigger file (motion id -> what planning saw of the raw files its job
    reads, as JSON, with MotionDB's version and the ``formats`` of what the job writes) when
    its content changed, so that its modification time tells the workflow when the job must
    run again (results of another version or format are made again); whether it wrote.
    Written while planning, before any job runs."""
    path = Path(path)
    doc = {"motiondb": __version__, "formats": dict(sorted(formats.items())),
           "motions": dict(sorted(entries.items()))}
    text = json.dumps(doc, indent=1) + "\n"
    try:
        if path.read_text(encoding="utf-8") == text:
            return False
    except OSError:
        pass
    write_atomic(path, text)
    return True


def stamp(path: Path) -> list[int] | None:
    """A file's size and modification time (ns), as the stages' fingerprints see raw files;
    None when it cannot be read."""
    try:
        info = path.stat()
    except OSError:
        return None
    return [info.st_size, info.st_mtime_ns]


@dataclass(frozen=True)
class MotionRun:
    """One motion's stage as last run: its status, its fingerprint and what it wrote (file
    name in the motion folder, or path below it, -> SHA-256)."""

    motion_id: str
    status: str
    fingerprint: str
    outputs: Mapping[str, str] = field(default_factory=dict)

    def to_json(self) -> str:
        """The key file's text."""
        return json.dumps({"format": RECORD_FORMAT, **asdict(self)}, indent=1,
                          sort_keys=True) + "\n"


def read_run(path: str | Path) -> MotionRun | None:
    """A motion's key file (None when missing or unreadable: the stage runs again)."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        return MotionRun(doc["motion_id"], doc["status"], doc["fingerprint"],
                         dict(doc["outputs"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def read_record(path: str | Path) -> dict[str, MotionRun]:
    """A batch record: motion id -> its run."""
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    return {m["motion_id"]: MotionRun(m["motion_id"], m["status"], m["fingerprint"],
                                      dict(m["outputs"])) for m in doc["motions"]}


def read_records(paths: Iterable[str | Path]) -> dict[str, MotionRun]:
    """Several batch records of one stage merged (motion id -> its run)."""
    runs: dict[str, MotionRun] = {}
    for path in paths:
        runs |= read_record(path)
    return dict(sorted(runs.items()))


def write_record(path: str | Path, stage: str, batch: str, runs: Sequence[MotionRun]) -> None:
    """Write a batch record atomically."""
    doc = {"format": RECORD_FORMAT, "stage": stage, "batch": batch,
           "motions": [asdict(run) for run in sorted(runs, key=lambda r: r.motion_id)]}
    write_atomic(path, json.dumps(doc, indent=1, sort_keys=True) + "\n")


def public_roots(layout: Layout, raw_root: str | None) -> tuple[tuple[str | Path, str], ...]:
    """The local folders a motion's public messages name ``raw/`` and ``derived/``."""
    return (*(((raw_root, RAW_PREFIX),) if raw_root else ()), (layout.root, DERIVED_PREFIX))


def digest_files(paths: Iterable[str | Path]) -> str:
    """SHA-256 over the contents of files (the project files a job reads), in the order given."""
    return fingerprint("files", [sha256(Path(p)) for p in paths])


def _outputs(layout: Layout, motion_id: str, stage: str) -> dict[str, str]:
    folder = layout.motion_dir(motion_id)
    return {p.relative_to(folder).as_posix(): sha256(p)
            for p in layout.stage_outputs(motion_id, stage) if p.is_file()}


def _still_there(layout: Layout, motion_id: str, run: MotionRun) -> bool:
    """Whether the files a run wrote are all there (their checksums are in the run; a file
    changed by hand shows in the next stage's fingerprint, not here)."""
    folder = layout.motion_dir(motion_id)
    return bool(run.outputs) and all((folder / name).is_file() for name in run.outputs)


@dataclass
class BatchOutcome:
    """What a batch job did: the runs of its motions, and which motions it computed."""

    runs: list[MotionRun]
    computed: list[str]


def run_batch(
    layout: Layout,
    stage: str,
    motion_ids: Sequence[str],
    fingerprint_of: Callable[[str], str],
    run_motion: Callable[[str], str],
    log: logging.Logger,
) -> BatchOutcome:
    """Run ``stage`` for each motion of a batch whose fingerprint changed since its last run.

    ``fingerprint_of(motion_id)`` gives the motion's fingerprint; ``run_motion(motion_id)``
    does the motion's work, writes its outputs (:meth:`Layout.stage_outputs`) and returns its
    status (``ok``, ``failed``, ``skipped``); it must not raise for a motion's own failure
    (see :func:`motiondb.stage.guarded`). The key file is written after the outputs, so a run
    killed in between is redone."""
    outcome = BatchOutcome([], [])
    for motion_id in motion_ids:
        key = layout.motion_key(motion_id, stage)
        try:
            wanted = fingerprint_of(motion_id)
        except Exception:  # unreadable inputs: the motion runs, and its run says why
            log.warning("motion %s: %s inputs unreadable", motion_id, stage, exc_info=True)
            wanted = ""
        previous = read_run(key)
        if (wanted and previous is not None and previous.fingerprint == wanted
                and _still_there(layout, motion_id, previous)):
            outcome.runs.append(previous)
            continue
        if key.exists():
            os.unlink(key)  # outputs are about to change: no stale key may vouch for them
        try:
            status = run_motion(motion_id)
        except Exception as exc:  # a motion's failure, never the batch's ...
            if isinstance(exc, OSError) and exc.errno in DISK_ERRNOS:
                raise  # ... but a full or read-only disk's
            log.error("motion %s: %s failed", motion_id, stage, exc_info=True)
            status = "failed"  # no status file: the tables read it as unreadable results
        run = MotionRun(motion_id, status, wanted, _outputs(layout, motion_id, stage))
        write_atomic(key, run.to_json())
        outcome.runs.append(run)
        outcome.computed.append(motion_id)
    log.info("%s: %d motions, %d computed, %d unchanged", stage, len(motion_ids),
             len(outcome.computed), len(motion_ids) - len(outcome.computed))
    return outcome
