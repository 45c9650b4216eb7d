"""Per-process accounting for the scale benchmark (``bench/scale.py``).

Python imports this module at the start of every interpreter whose ``PYTHONPATH`` holds this
folder. When ``MOTIONDB_BENCH_ACCOUNTS`` names a file, the process appends one JSON line to it
at exit: its command line, its own CPU time (user + system, s; children not included, they
account for themselves) and its peak resident memory (MB). Snakemake and each of its jobs (a
``script:`` job is ``python .snakemake/scripts/tmpXXXX.<script>.py``) are such processes.
"""

from __future__ import annotations

import atexit
import json
import os
import resource
import sys

_ACCOUNTS = os.environ.get("MOTIONDB_BENCH_ACCOUNTS")


def _peak_rss_mb() -> float:
    """Peak resident memory of this program, MB: ``VmHWM`` of its own address space
    (``ru_maxrss`` would also hold the parent's size at the ``fork`` before ``exec``)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _account() -> None:
    """Append this process's line (one ``write`` on an ``O_APPEND`` file: lines of processes
    that end at the same time do not interleave)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    line = json.dumps({"argv": sys.argv, "cpu_s": own.ru_utime + own.ru_stime,
                       "max_rss_mb": _peak_rss_mb()})
    descriptor = os.open(_ACCOUNTS, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(descriptor, (line + "\n").encode())
    finally:
        os.close(descriptor)


if _ACCOUNTS:
    atexit.register(_account)
