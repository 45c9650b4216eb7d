"""The message layer of the raw dataset's checks: problems, the error that lists them, and words.

Every problem reads "<file>: <field>: expected ..., found ...", the field being a JSON path such
as ``subjects[1].marker_set``; unknown ids and file names come with a "did you mean" suggestion.
`printable` and `problems_report` show problems on a terminal.
"""

from __future__ import annotations

import difflib
import errno
import json
import stat
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from motiondb.errors import DatasetError, InputError

#: Candidates beyond which file names get no spelling suggestions (difflib is quadratic).
MAX_SUGGESTION_CANDIDATES = 2_000


class Problem(NamedTuple):
    """A problem found in a file: the file, the field (None: the whole file), the problem, and
    the full message "<file>: <field>: <problem>"."""

    path: str
    message: str
    field: str | None
    problem: str

    @classmethod
    def of(cls, error: InputError) -> Problem:
        """The problem an InputError reports."""
        return cls(str(error.path), str(error), error.field, error.problem)


def raise_if(errors: Sequence[InputError]) -> None:
    """DatasetError listing `errors`, if there are any."""
    if errors:
        raise DatasetError(errors)


def problems_report(root: str | Path, messages: Sequence[str], limit: int = 10) -> str:
    """The problems of the raw dataset at `root` (messages of `validate_dataset`) as a planning
    workflow shows them: the count and the first `limit` ('' when there are none)."""
    if not messages:
        return ""
    lines = [
        printable(f"MotionDB: the raw dataset {root} has {len(messages)} problem(s); the motions "
                  f"concerned fail, the others run (`motiondb validate {root}` lists them all):"),
        *(f"  {printable(m)}" for m in messages[:limit]),
    ]
    if len(messages) > limit:
        lines.append(f"  ... and {len(messages) - limit} more")
    return "\n".join(lines)


def printable(text: str) -> str:
    """`text` with the characters a terminal would not show as themselves (newlines, controls,
    bidi overrides, zero-width spaces) escaped as in Python strings."""
    return "".join(
        c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text
    )


# --- words --------------------------------------------------------------------------------------


def did_you_mean(word: str, options: Iterable[str]) -> str:
    """'; did you mean ...?' for the options close to `word`, or ''.

    A case-insensitive equal if there is one, else abbreviations ('f': 'female') and spellings
    (among at most MAX_SUGGESTION_CANDIDATES options).
    """
    choices = sorted(set(options) - {word})
    folded = word.casefold()
    close = [o for o in choices if o.casefold() == folded]
    if not close:
        close = [o for o in choices if folded and o.casefold().startswith(folded)]
        if len(choices) <= MAX_SUGGESTION_CANDIDATES:
            close += difflib.get_close_matches(word, choices, n=3, cutoff=0.6)
        close = list(dict.fromkeys(close))[:3]
    return f"; did you mean {' or '.join(repr(o) for o in close)}?" if close else ""


def unknown_id(what: str, value: str, known: Iterable[str], where: str = "") -> str:
    """Problem text for an id that is not among `known`, with a suggestion."""
    known = sorted(set(known))
    where = f" ({where})" if where else ""
    expected = f"expected a known {what}{where}, found {short(value, 100)}"
    hint = did_you_mean(value, known)
    if hint:
        return expected + hint
    return f"{expected}; known: {quoted_list(known)}" if known else f"{expected}; none are defined"


def one_of(options: Sequence[Any]) -> str:
    """'one of' and the options, quoted."""
    return "one of " + ", ".join(
        json.dumps(o) if not isinstance(o, str) else repr(o) for o in options
    )


def quoted_list(items: Sequence[str], limit: int = 12) -> str:
    """The items quoted, the first `limit` of them and their count when there are more."""
    shown = ", ".join(repr(i) for i in items[:limit])
    return shown if len(items) <= limit else f"{shown}, ... ({len(items)} in all)"


def short(text: str, limit: int = 60) -> str:
    """`text` quoted, cut to `limit` characters."""
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


def os_problem(exc: OSError) -> str:
    """What an operating system error found, in words."""
    if exc.errno == errno.ELOOP:
        return "a loop of symbolic links"
    return (exc.strerror or type(exc).__name__).lower()


def file_type(mode: int) -> str:
    """The kind of a file that is not a regular one, from its `st_mode`."""
    kinds = (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "a special file")
