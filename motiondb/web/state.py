"""The site build's state: the key of every file the last build made, so that a rebuild makes
only the files whose inputs changed.

A file's key is a digest of everything it is made from (see :mod:`motiondb.web.site`). The
state is a JSON file next to the site folder (``<site>.state.json``), never inside it, so it
is not published; a file is kept when its key is the recorded one and it is still there with
the recorded size and modification time (a file removed or edited by hand is made again). A
missing or unreadable state makes every file again: the state only ever saves work.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from motiondb.files import write_atomic

STATE_FORMAT = 1


@dataclass(frozen=True)
class Entry:
    """A file as the last build left it: its key, size and modification time (ns)."""

    key: str
    size: int
    mtime_ns: int


def digest(*parts: object) -> str:
    """SHA-256 (hex) of ``parts`` as canonical JSON (sorted keys; other values as ``str``)."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def files_digest(paths: Iterable[Path], root: Path) -> str:
    """SHA-256 (hex) of files' names (relative to ``root``) and bytes, in name order."""
    sha = hashlib.sha256()
    for path in sorted(paths, key=lambda p: p.relative_to(root).as_posix()):
        name = path.relative_to(root).as_posix().encode()
        data = path.read_bytes()
        sha.update(b"%d:%s%d:" % (len(name), name, len(data)))
        sha.update(data)
    return sha.hexdigest()


def listing(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file below ``folder`` (relative POSIX path -> size, modification time in ns);
    empty when the folder does not exist. Links are not followed."""
    found: dict[str, tuple[int, int]] = {}
    pending = [(str(folder), "")]
    while pending:
        path, prefix = pending.pop()
        try:
            entries = list(os.scandir(path))
        except (FileNotFoundError, NotADirectoryError):
            continue
        for entry in entries:
            if entry.is_dir(follow_symlinks=False):
                pending.append((entry.path, f"{prefix}{entry.name}/"))
            elif entry.is_file(follow_symlinks=False):
                stat = entry.stat(follow_symlinks=False)
                found[f"{prefix}{entry.name}"] = (stat.st_size, stat.st_mtime_ns)
    return found


@dataclass
class State:
    """A build's state: its files' entries, and values it derived from inputs, by name, with
    the key of the inputs (so a value is derived again only when they change)."""

    files: dict[str, Entry] = field(default_factory=dict)
    memo: dict[str, tuple[str, Any]] = field(default_factory=dict)


def load_state(path: Path) -> State:
    """The state in a file: empty when it is missing, unreadable or of another format."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        if doc.get("format") != STATE_FORMAT:
            return State()
        return State({name: Entry(key, size, mtime) for name, (key, size, mtime)
                      in doc["files"].items()},
                     {name: (key, value) for name, (key, value) in doc["memo"].items()})
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return State()


def save_state(path: Path, state: State) -> None:
    """Write a state file atomically."""
    files = {name: [e.key, e.size, e.mtime_ns] for name, e in sorted(state.files.items())}
    memo = {name: list(known) for name, known in sorted(state.memo.items())}
    write_atomic(path, json.dumps({"format": STATE_FORMAT, "files": files, "memo": memo},
                                  separators=(",", ":"), ensure_ascii=False) + "\n")
