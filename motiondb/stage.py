"""Per-motion stages and their outcome: a failure in one motion is that motion's record.

Every per-motion job (ingest, reconstruct, analysis, video) runs its work through
:func:`guarded`: any exception (bad input, a bug, a MemoryError, the stage's time limit) becomes
a :class:`StageStatus` of ``failed`` with a message, the job writes its outputs (empty tables
where the work failed) and exits normally, so the workflow goes on with the other motions and
every dataset-wide step still runs. The status lands in ``<results>/motions/<id>/<stage>.json``
(for ingestion: in its manifest, ``manifest.json``), and the tables rule turns them into the
``motion_stages`` table, the ``status``/``failed_stage``/``error`` columns of ``motions`` and
the run report.

Messages are public (tables, site): local paths are written relative to the raw dataset
(``raw/...``) and the results folder (``derived/...``) by :func:`public_message`.
"""

from __future__ import annotations

import errno
import json
import logging
import signal
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TypeVar

from motiondb.errors import MotionDBError
from motiondb.files import write_atomic

STATUS_FORMAT = 1
DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)  # full or read-only results disk
T = TypeVar("T")


class StageTimeout(MotionDBError):
    """A stage ran past its time limit."""


@dataclass(frozen=True)
class StageStatus:
    """The outcome of one stage of one motion: ``ok``, ``failed`` (``error`` says why) or
    ``skipped`` (an earlier stage failed, or nothing to do; ``error`` says why), and the
    outputs the privacy gate must keep from every public output (e.g. unblurred videos)."""

    motion_id: str
    stage: str
    status: str
    error: str | None = None
    withheld: tuple[dict, ...] = ()  # {path, sha256} of outputs never to be published

    def to_json(self) -> str:
        """The status file's text."""
        return json.dumps({"format": STATUS_FORMAT, **asdict(self)}, indent=1) + "\n"


def read_status(path: str | Path) -> StageStatus:
    """A stage status file written by :func:`write_status` (or a motion's manifest)."""
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    stage = doc.get("stage", "ingest")
    return StageStatus(doc["motion_id"], stage, doc["status"], doc.get("error"))


def write_status(path: str | Path, status: StageStatus) -> None:
    """Write a stage status file atomically."""
    write_atomic(path, status.to_json())


def public_message(text: str, roots: Sequence[tuple[str | Path, str]]) -> str:
    """``text`` with each local root folder replaced by its public name, e.g. the raw dataset
    folder by ``raw`` and the results folder by ``derived`` (longest roots first)."""
    spellings = {(form, name) for root, name in roots
                 for form in (str(Path(root).resolve()), str(Path(root)))
                 if form not in ("", ".", "/")}
    for root, name in sorted(spellings, key=lambda pair: -len(pair[0])):
        text = text.replace(root.rstrip("/") + "/", name + "/")
    return text


def describe(exc: BaseException) -> str:
    """A one-line description: the message of MotionDB's own errors (which name the file),
    the exception type for anything else (an internal error; the job's log has the traceback)."""
    if isinstance(exc, MotionDBError):
        return str(exc)
    if isinstance(exc, MemoryError):
        return "out of memory (MemoryError); see the job's log"
    detail = str(exc).splitlines()[0] if str(exc) else ""
    return f"internal error {type(exc).__name__}{': ' + detail if detail else ''} (see the log)"


@contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`StageTimeout` in the main thread after ``seconds`` (None or 0: no limit).

    Uses SIGALRM, so it interrupts Python code, not a long call inside a C extension."""
    if not seconds:
        yield
        return

    def expire(signum: int, frame: object) -> None:
        raise StageTimeout(f"took longer than the stage time limit of {seconds:g} s "
                           "(limits.stage_timeout_s)")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def guarded(
    motion_id: str,
    stage: str,
    work: Callable[[], T],
    log: logging.Logger,
    *,
    timeout_s: float | None = None,
    roots: Sequence[tuple[str | Path, str]] = (),
) -> tuple[T | None, StageStatus]:
    """Run one stage's ``work`` for one motion; (its result, ok) or (None, failed and why).

    Every exception is caught and logged with its traceback, except KeyboardInterrupt,
    SystemExit and a full or read-only disk; the returned message names the motion's files by
    their public paths."""
    try:
        with time_limit(timeout_s):
            result = work()
    except Exception as exc:  # any failure is this motion's, never the run's ...
        if isinstance(exc, OSError) and exc.errno in DISK_ERRNOS:
            raise  # ... but a full or read-only disk's: the job fails and says so
        log.error("motion %s: %s failed", motion_id, stage, exc_info=True)
        return None, StageStatus(motion_id, stage, "failed", public_message(describe(exc), roots))
    return result, StageStatus(motion_id, stage, "ok")
