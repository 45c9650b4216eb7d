"""Domain exceptions: every error names where it happened, what was expected and what was found."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


class MotionDBError(Exception):
    """Base class of all errors raised by MotionDB on bad input or configuration."""


class InputError(MotionDBError):
    """A file or value given to MotionDB is malformed.

    The message always starts with the file (and field, when known) so that a user can find it.
    """

    def __init__(
        self,
        path: str | Path | None,
        problem: str,
        *,
        field: str | None = None,
    ) -> None:
        self.path = None if path is None else str(path)
        self.field = field
        self.problem = problem
        where = self.path or "<input>"
        if field:
            where = f"{where}: {field}"
        super().__init__(f"{where}: {problem}")


class DatasetError(InputError):
    """A file is unusable; `errors` holds every problem found (at least one)."""

    def __init__(self, errors: Sequence[InputError]) -> None:
        self.errors = tuple(errors)
        first = self.errors[0]
        if len(self.errors) == 1:
            super().__init__(first.path, first.problem, field=first.field)
        else:
            listing = "\n".join(f"  {error}" for error in self.errors)
            super().__init__(first.path, f"{len(self.errors)} problems:\n{listing}")


class ModelError(MotionDBError):
    """The reference-model definition is inconsistent."""
