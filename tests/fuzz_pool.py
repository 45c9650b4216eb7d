"""The worker pool of the fuzzers (``fuzzing.py``, ``metadata_fuzzing.py``): each of a few worker
processes runs one case at a time, one JSON line each way, under a time limit.

A worker over its case's deadline is killed and replaced (the case is a hang), as is one whose
process ends instead of answering (the case is a death); the other workers go on. A fuzzer
subclasses :class:`Worker` with what is its own: how its process starts, the line a case is sent
as, how an answer becomes its result and what the result of a case without an answer is.
"""

from __future__ import annotations

import json
import math
import select
import subprocess
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Generic, Protocol, TypeVar


class Numbered(Protocol):
    """A case; results come in the order of its ``id``."""

    @property
    def id(self) -> int: ...


CaseT = TypeVar("CaseT", bound=Numbered)
ResultT = TypeVar("ResultT")


class Worker(ABC, Generic[CaseT, ResultT]):
    """One worker process (``command``; stdin and stdout piped, stderr dropped) and its case."""

    def __init__(self, command: Sequence[str], env: Mapping[str, str]) -> None:
        self.process = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            text=True, env=env,
        )
        assert self.process.stdin is not None and self.process.stdout is not None
        self.stdin, self.stdout = self.process.stdin, self.process.stdout
        self.case: CaseT | None = None
        self.deadline = math.inf

    @abstractmethod
    def request(self, case: CaseT) -> dict[str, Any]:
        """The JSON object ``case`` is sent as."""

    @abstractmethod
    def result(self, case: CaseT, answer: dict[str, Any]) -> ResultT:
        """The result of ``case`` from the worker's answer."""

    @abstractmethod
    def lost(self, case: CaseT, outcome: str, detail: str) -> ResultT:
        """The result of ``case`` without an answer: ``outcome`` is ``hang`` or ``died``,
        ``detail`` the time limit or the exit status."""

    def start(self, case: CaseT, timeout_s: float) -> None:
        """Send ``case``, to be answered within ``timeout_s``."""
        self.case, self.deadline = case, time.monotonic() + timeout_s
        self.stdin.write(json.dumps(self.request(case)) + "\n")
        self.stdin.flush()

    def answer(self) -> ResultT | None:
        """The result of its case, or None when the process ended instead of answering."""
        assert self.case is not None
        line = self.stdout.readline()
        if not line:
            return None
        case, self.case = self.case, None
        return self.result(case, json.loads(line))

    def stop(self) -> int:
        """End the process (it is ours) and return its exit status."""
        self.process.kill()
        status = self.process.wait()
        self.stdin.close()
        self.stdout.close()
        return status


def run_pool(
    cases: Iterable[CaseT],
    start: Callable[[], Worker[CaseT, ResultT]],
    *,
    workers: int,
    timeout_s: float,
) -> list[ResultT]:
    """Every case run by a pool of ``workers`` processes made by ``start``, each case within
    ``timeout_s``; results in case order. A worker that hangs or dies is replaced."""
    queue = deque(cases)
    pool = [start() for _ in range(max(1, min(workers, len(queue))))]
    results: list[tuple[int, ResultT]] = []
    try:
        while queue or any(w.case is not None for w in pool):
            for worker in pool:
                if worker.case is None and queue:
                    worker.start(queue.popleft(), timeout_s)
            busy = [w for w in pool if w.case is not None]
            wait = max(min(w.deadline for w in busy) - time.monotonic(), 0.0)
            readable = select.select([w.stdout for w in busy], [], [], wait)[0]
            for i, worker in enumerate(pool):
                case = worker.case
                if case is None:
                    continue
                if worker.stdout in readable:
                    result = worker.answer()
                    if result is None:
                        result = worker.lost(case, "died", f"exit status {worker.stop()}")
                        pool[i] = start()
                elif time.monotonic() >= worker.deadline:
                    worker.stop()
                    result = worker.lost(case, "hang", f"over {timeout_s:g} s")
                    pool[i] = start()
                else:
                    continue
                results.append((case.id, result))
    finally:
        for worker in pool:
            worker.stop()
    return [result for _, result in sorted(results, key=lambda pair: pair[0])]
