"""File output and checksums: every file MotionDB writes appears complete or not at all."""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import os
from pathlib import Path

_UMASK = os.umask(0)
os.umask(_UMASK)
_TEMPORARY = itertools.count()


def write_atomic(path: str | Path, content: str | bytes) -> None:
    """Write ``content`` to ``path`` through a temporary file in the same folder, then rename.

    The temporary file is created exclusively, with the usual mode (``0o666`` less the umask),
    named by the process and a counter (quicker than :func:`tempfile.mkstemp`'s random names:
    the website writes 100,000s of files); missing folders are made."""
    data = content.encode() if isinstance(content, str) else content
    folder, name = os.path.split(os.fspath(path))
    while True:
        tmp = os.path.join(folder, f".{name}.{os.getpid()}.{next(_TEMPORARY)}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:  # left by a process of the same id that stopped
            continue
        except FileNotFoundError:
            os.makedirs(folder, exist_ok=True)
    try:
        with open(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def sha256(path: str | Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
