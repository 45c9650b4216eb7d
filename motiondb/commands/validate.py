"""`motiondb validate RAW`: check a raw dataset before a long run.

Checks what the workflow checks when it loads the dataset (schemas, references, files on disk
and where their links lead, names of folders and files, the project's taxonomy, MotionDB's
marker sets and the dataset's own), and with ``--deep`` also reads every C3D file (the trials
and static trials; slow).
Prints every problem as "<file>: <field>: <problem>" and a summary; ``--json`` prints one JSON
object instead. Exit status: 0 valid, 1 problems, 2 unusable (no valid dataset.yaml, subjects/
or motions/: nothing can be loaded).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from motiondb.raw.messages import Problem
    from motiondb.raw.records import RawDataset

Status = Literal["valid", "problems", "unusable"]
EXIT_CODES: dict[Status, int] = {"valid": 0, "problems": 1, "unusable": 2}


@dataclass(frozen=True)
class Report:
    """The outcome of checking a raw dataset: its problems, and the dataset unless unusable."""

    root: Path
    problems: tuple[Problem, ...]
    dataset: RawDataset | None

    @property
    def status(self) -> Status:
        """'valid', 'problems' or 'unusable'."""
        if self.dataset is None:
            return "unusable"
        return "problems" if self.problems else "valid"

    def summary(self) -> str:
        """One line: what was found and the number of problems."""
        from motiondb.raw.messages import printable

        files = len({p.path for p in self.problems})
        found = f"{len(self.problems)} problem(s) in {files} file(s)"
        if self.dataset is None:
            return printable(f"{self.root}: unusable, {found}")
        d = self.dataset
        counts = f"{len(d.motions)} valid motion(s), {len(d.subjects)} subject(s), " \
                 f"{len(d.objects)} object(s)"
        return printable(f"{self.root}: {counts}; {found if self.problems else 'valid'}")

    def as_json(self) -> dict:
        """A JSON-ready view: status, counts of valid records, every problem."""
        d = self.dataset
        return {
            "root": str(self.root),
            "status": self.status,
            "motions": len(d.motions) if d else 0,
            "subjects": len(d.subjects) if d else 0,
            "objects": len(d.objects) if d else 0,
            "problems": [
                {"file": p.path, "field": p.field, "problem": p.problem, "message": p.message}
                for p in self.problems
            ],
        }


def check(root: Path, *, deep: bool = False) -> Report:
    """Check the raw dataset at `root` as the workflow loads it (with the project's taxonomy,
    MotionDB's and the dataset's marker sets); `deep`: also read each valid motion's C3D
    files."""
    from motiondb.errors import DatasetError
    from motiondb.raw.loader import load_dataset
    from motiondb.raw.markersets import known_ids
    from motiondb.raw.markersets import problems as marker_set_problems
    from motiondb.raw.messages import Problem
    from motiondb.taxonomy import load_tree

    try:
        dataset = load_dataset(root, resolve_tag=load_tree().resolve, marker_sets=known_ids(root))
    except DatasetError as exc:
        return Report(root, tuple(Problem.of(e) for e in exc.errors), None)
    problems = [*dataset.problems, *map(Problem.of, marker_set_problems(root)),
                *(_c3d_problems(dataset) if deep else [])]
    return Report(root, tuple(sorted(problems, key=lambda p: p.path)), dataset)


def _c3d_problems(dataset: RawDataset) -> list[Problem]:
    from motiondb.errors import InputError
    from motiondb.formats.c3d import read_c3d
    from motiondb.raw.messages import Problem

    found = []
    for motion in dataset.motions:
        trials = [s.static_trial for s in motion.subjects if s.static_trial is not None]
        for file in (motion.c3d, *trials):
            try:
                read_c3d(file.source)
            except InputError as exc:
                found.append(Problem.of(exc))
    return found


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `validate`."""
    parser.add_argument("raw", type=Path, help="the raw dataset folder")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--deep", action="store_true",
                        help="also read every C3D file (trials and static trials; slow)")
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from motiondb.raw.messages import printable

    report = check(args.raw, deep=args.deep)
    if args.json:
        print(json.dumps(report.as_json(), indent=1))
    else:
        for problem in report.problems:
            print(printable(problem.message))
        print(report.summary())
    return EXIT_CODES[report.status]
