"""The site build's state: the key of every file the last build made, so that a rebuild makes
only the files whose inputs changed.

A file's key is a digest of everything it is made from (see :mod:`motiondb.web.site`). The
state is an SQLite database next to the site folder (``<site>.state.sqlite``), never inside
it, so it is not published, and it is read one file or group at a time, so a build holds
neither the state nor a listing of the site. A file is kept when its key is the recorded one
and it is still there with the recorded size and modification time (a file removed or edited
by hand is made again). A build's changes are one transaction, committed when the build
ends; a missing, unreadable or older state makes every file again: the state only ever saves
work.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sqlite3
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

STATE_FORMAT = 2

_SCHEMA = """
CREATE TABLE meta (format INTEGER NOT NULL, build INTEGER NOT NULL);
CREATE TABLE files (name TEXT PRIMARY KEY, key TEXT, size INTEGER NOT NULL,
                    mtime_ns INTEGER NOT NULL, grp TEXT, build INTEGER NOT NULL);
CREATE INDEX files_grp ON files (grp);
CREATE TABLE memo (name TEXT PRIMARY KEY, key TEXT NOT NULL, value TEXT NOT NULL,
                   build INTEGER NOT NULL);
"""


@dataclass(frozen=True)
class Entry:
    """A file as the last build left it: its key (None: made again by every build), size
    and modification time (ns)."""

    key: str | None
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


def names(folder: Path) -> Iterator[str]:
    """The relative POSIX paths of the files and links below ``folder`` (none when it does
    not exist), folder by folder; nothing is stat'ed."""
    pending = [(str(folder), "")]
    while pending:
        path, prefix = pending.pop()
        try:
            with os.scandir(path) as entries:
                found = [(e.name, e.is_dir(follow_symlinks=False), e.path) for e in entries]
        except (FileNotFoundError, NotADirectoryError):
            continue
        for name, is_dir, full in found:
            if is_dir:
                pending.append((full, f"{prefix}{name}/"))
            else:
                yield f"{prefix}{name}"


class State:
    """A build's view of the state database at ``path``: what the last build recorded (read
    on demand) and what this build records (``build``: its number). Open with :func:`open_state`."""

    def __init__(self, con: sqlite3.Connection, build: int) -> None:
        self._con = con
        self.build = build

    def entries(self, names: Iterable[str]) -> dict[str, Entry]:
        """The last build's entries of those of ``names`` it recorded."""
        out = {}
        for name in names:
            row = self._con.execute("SELECT key, size, mtime_ns FROM files WHERE name = ?",
                                    (name,)).fetchone()
            if row is not None:
                out[name] = Entry(*row)
        return out

    def group(self, group: str) -> dict[str, Entry]:
        """The entries recorded as members of ``group``."""
        return {name: Entry(key, size, mtime) for name, key, size, mtime in self._con.execute(
            "SELECT name, key, size, mtime_ns FROM files WHERE grp = ?", (group,))}

    def keep(self, names: Iterable[str]) -> None:
        """Record files as made by this build with their last entries."""
        self._con.executemany("UPDATE files SET build = ? WHERE name = ?",
                              ((self.build, n) for n in names))

    def record(self, name: str, entry: Entry) -> None:
        """Record a file made by this build (in no group)."""
        self._con.execute("INSERT OR REPLACE INTO files VALUES (?, ?, ?, ?, NULL, ?)",
                          (name, entry.key, entry.size, entry.mtime_ns, self.build))

    def set_group(self, group: str, names: Iterable[str]) -> None:
        """Make files recorded by this build the members of ``group``."""
        self._con.executemany("UPDATE files SET grp = ? WHERE name = ? AND build = ?",
                              ((group, n, self.build) for n in names))

    def memo(self, name: str) -> tuple[str, Any] | None:
        """The key and value the last build recorded under ``name``."""
        row = self._con.execute("SELECT key, value FROM memo WHERE name = ?",
                                (name,)).fetchone()
        return None if row is None else (row[0], json.loads(row[1]))

    def set_memo(self, name: str, key: str, value: Any) -> None:
        """Record a value under ``name`` derived from inputs with ``key``."""
        self._con.execute("INSERT OR REPLACE INTO memo VALUES (?, ?, ?, ?)",
                          (name, key, json.dumps(value, sort_keys=True), self.build))

    def keep_memo(self, name: str) -> bool:
        """Keep the value the last build recorded under ``name``; whether there was one."""
        return self._con.execute("UPDATE memo SET build = ? WHERE name = ?",
                                 (self.build, name)).rowcount > 0

    def stale(self, present: Iterable[str]) -> list[str]:
        """Of the files ``present`` in the folder, those this build did not make or keep
        (sorted); forgets the recorded files it did not make or keep."""
        con = self._con
        con.execute("CREATE TEMP TABLE present (name TEXT)")
        con.executemany("INSERT INTO present VALUES (?)", ((n,) for n in present))
        con.execute("DELETE FROM files WHERE build != ? AND (grp IS NULL OR grp NOT IN "
                    "(SELECT name FROM memo WHERE build = ?))", (self.build, self.build))
        con.execute("DELETE FROM memo WHERE build != ?", (self.build,))
        stale = sorted(n for (n,) in con.execute(
            "SELECT p.name FROM present p WHERE NOT EXISTS "
            "(SELECT 1 FROM files f WHERE f.name = p.name)"))
        con.execute("DROP TABLE present")
        return stale


@contextlib.contextmanager
def open_state(path: Path) -> Iterator[State]:
    """The state database at ``path`` for one build, in one transaction committed when the
    block ends without an error (rolled back otherwise, so the last build's record stays). A
    database that cannot be read or is of another format is replaced by an empty one."""
    path = Path(path)
    con = _connect(path)
    try:
        con.execute("BEGIN IMMEDIATE")
        (last,) = con.execute("SELECT build FROM meta").fetchone()
        con.execute("UPDATE meta SET build = ?", (last + 1,))
        yield State(con, last + 1)
        con.execute("COMMIT")
    except BaseException:
        if con.in_transaction:
            con.execute("ROLLBACK")
        raise
    finally:
        con.close()


def _connect(path: Path) -> sqlite3.Connection:
    """A connection to the state database at ``path``, made empty when it is missing, cannot
    be read or is of another format."""
    con = sqlite3.connect(path, isolation_level=None)
    try:
        row = con.execute("SELECT format FROM meta").fetchone()
        if row is not None and row[0] == STATE_FORMAT:
            return con
    except sqlite3.DatabaseError:
        pass
    con.close()
    for stale in (path, path.with_name(f"{path.name}-journal")):
        stale.unlink(missing_ok=True)
    con = sqlite3.connect(path, isolation_level=None)
    con.executescript(_SCHEMA)
    con.execute("INSERT INTO meta VALUES (?, 0)", (STATE_FORMAT,))
    return con
