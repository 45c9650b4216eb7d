"""Run a command in its own process group for the test session (``tests/conftest.py``).

    python tests/watchdog.py SESSION_PID STATUS LOG COMMAND...

The command's output goes to LOG; when it ends, its exit status is written atomically to
STATUS; when the pytest process SESSION_PID is gone first, the command's group is killed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time


def main(session: int, status: str, log: str, command: list[str]) -> int:
    """Watch ``command``; its exit status (1 when the session ended first)."""
    with open(log, "w") as output:
        run = subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT,
                               start_new_session=True)
    while run.poll() is None:
        try:
            os.kill(session, 0)
        except ProcessLookupError:
            os.killpg(run.pid, signal.SIGKILL)
            return 1
        time.sleep(0.5)
    with open(status + ".part", "w") as handle:
        handle.write(str(run.returncode))
    os.replace(status + ".part", status)
    return run.returncode


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4:]))
