"""The checks of a raw dataset's documents beyond their schemas: plausibility and references.

A subject's height, mass and measurements must be plausible, an object's markers must define a
pose, and a motion must name known subjects, objects, marker sets, tags, institution and project,
and files that exist (see :mod:`motiondb.raw.folder`), each once; a motion that names a rejected
subject or object is rejected too.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import date
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from motiondb.errors import DatasetError, InputError
from motiondb.raw.folder import (
    DATASET_FILE,
    OBJECTS_DIR,
    SUBJECTS_DIR,
    Named,
    named_files,
    normal_path,
)
from motiondb.raw.messages import short, unknown_id
from motiondb.raw.records import ANTHROPOMETRIC_NAMES, DatasetInfo, ObjectModel

HEIGHT_RANGE_M = (0.5, 2.5)
MASS_RANGE_KG = (10.0, 300.0)
#: Shortest plausible manual measurement; anything shorter was most likely written in metres.
MIN_MEASUREMENT_MM = 10.0
#: Markers of an object must span a plane to this tolerance (metres) to define its pose.
MARKER_PLANE_TOLERANCE_M = 1e-3

#: Maps a tag term to its node id, raising InputError for an unknown term.
TagResolver = Callable[[str], str]
Entry = Any  # a loaded record, the DatasetError that rejected its file, or None (not loaded)


# --- dataset.yaml -------------------------------------------------------------------------------


def info_errors(doc: Mapping[str, Any], path: Path) -> list[InputError]:
    """Ids of dataset.yaml: unique, and projects run by institutions it lists."""
    institutions = [i["id"] for i in doc["institutions"]]
    errors = _duplicate_errors(
        institutions, path, lambda i: f"institutions[{i}].id", "institution id"
    )
    errors += _duplicate_errors(
        [p["id"] for p in doc["projects"]], path, lambda i: f"projects[{i}].id", "project id"
    )
    errors += [
        InputError(
            path,
            unknown_id("institution", p["institution"], institutions, "in institutions"),
            field=f"projects[{index}].institution",
        )
        for index, p in enumerate(doc["projects"])
        if p["institution"] not in institutions
    ]
    return errors


# --- subjects -----------------------------------------------------------------------------------


def subject_errors(doc: Mapping[str, Any], path: Path) -> list[InputError]:
    """Plausibility: height, mass, and measurements (mm) between 10 mm and the body height."""
    height, mass = doc["height"], doc["mass"]
    errors = []
    if not HEIGHT_RANGE_M[0] <= height <= HEIGHT_RANGE_M[1]:
        errors.append(InputError(path, _height_problem(height), field="height"))
    if not MASS_RANGE_KG[0] <= mass <= MASS_RANGE_KG[1]:
        low, high = MASS_RANGE_KG
        problem = f"expected a body mass in kilograms between {low:g} and {high:g}, found {mass:g}"
        errors.append(InputError(path, problem, field="mass"))
    measured = doc.get("anthropometrics", {})
    errors += [
        InputError(path, problem, field=f"anthropometrics.{name}")
        for name in ANTHROPOMETRIC_NAMES
        if measured.get(name) is not None
        and (problem := _measurement_problem(measured[name], height)) is not None
    ]
    return errors


def _height_problem(height: float) -> str:
    low, high = HEIGHT_RANGE_M
    hint = ""
    if 50 <= height <= 250:
        hint = f" (centimetres? write {height / 100:g})"
    elif 500 <= height <= 2500:
        hint = f" (millimetres? write {height / 1000:g})"
    return f"expected a body height in metres between {low:g} and {high:g}, found {height:g}{hint}"


def _measurement_problem(length_mm: float, height_m: float) -> str | None:
    if length_mm < MIN_MEASUREMENT_MM:
        return (
            f"expected a length in millimetres of at least {MIN_MEASUREMENT_MM:g}, found "
            f"{length_mm:g} (metres? write {length_mm * 1000:g})"
        )
    plausible_height = HEIGHT_RANGE_M[0] <= height_m <= HEIGHT_RANGE_M[1]
    if plausible_height and length_mm >= height_m * 1000:
        return (
            f"expected a length in millimetres below the body height ({height_m * 1000:g} mm), "
            f"found {length_mm:g}"
        )
    return None


# --- objects ------------------------------------------------------------------------------------


def object_errors(doc: Mapping[str, Any], path: Path) -> list[InputError]:
    """An object's markers must span a plane, so that they define a pose."""
    if _spans_plane(list(doc["markers"].values())):
        return []
    problem = (
        f"expected markers that span a plane (not all on one line, within "
        f"{MARKER_PLANE_TOLERANCE_M * 1000:g} mm), so that they define a pose; found "
        f"them on a line"
    )
    return [InputError(path, problem, field="markers")]


def _spans_plane(positions: Sequence[Sequence[float]]) -> bool:
    centred = np.asarray(positions, dtype=float) - np.mean(positions, axis=0)
    return int(np.linalg.matrix_rank(centred, tol=MARKER_PLANE_TOLERANCE_M)) >= 2


# --- motions ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Context:
    """What motions are checked against; subjects and objects map every id on disk."""

    info: DatasetInfo
    subjects: Mapping[str, Entry]
    objects: Mapping[str, Entry]
    resolve_tag: TagResolver | None
    marker_sets: Collection[str] | None

    def dependency_errors(self) -> Iterator[InputError]:
        """The problems of the subject and object files that were rejected."""
        for entry in (*self.subjects.values(), *self.objects.values()):
            if isinstance(entry, DatasetError):
                yield from entry.errors


def motion_problems(
    doc: Mapping[str, Any], path: Path, located: Mapping[str, Path | str], context: Context
) -> tuple[tuple[str, ...], list[InputError]]:
    """The tags of the motion in `doc` (the file `path`) as node ids, and every problem of it,
    against `context` and its named files, `located` (field → real path, or its problem)."""
    tags, tag_errors = resolve_tags(doc.get("tags", []), path, context.resolve_tag)
    return tags, [
        *_subject_reference_errors(doc["subjects"], path, context.subjects, context.marker_sets),
        *_object_reference_errors(doc.get("objects", []), path, context.objects),
        *_dataset_reference_errors(doc, path, context.info),
        *_date_errors(doc["date"], path),
        *tag_errors,
        *_motion_file_errors(doc, path, located),
    ]


def _reference_errors(
    item_id: str, entries: Mapping[str, Entry], path: Path, at: str, what: str, folder: str
) -> list[InputError]:
    """An id must name a file in `folder` that loaded without problems."""
    if item_id not in entries:
        where = f"a file {folder}/<id>.yaml"
        return [InputError(path, unknown_id(what, item_id, entries, where), field=at)]
    entry = entries[item_id]
    if isinstance(entry, DatasetError):
        count = len(entry.errors)
        problem = f"expected a valid {what}, found {count} problem(s) in {entry.path}"
        return [InputError(path, problem, field=at)]
    return []


def _subject_reference_errors(
    listed: Sequence[Mapping[str, Any]],
    path: Path,
    subjects: Mapping[str, Entry],
    marker_sets: Collection[str] | None,
) -> list[InputError]:
    errors = [
        error
        for index, entry in enumerate(listed)
        for error in _reference_errors(
            entry["id"], subjects, path, f"subjects[{index}].id", "subject", SUBJECTS_DIR
        )
    ]
    if marker_sets is not None:
        errors += [
            InputError(
                path,
                unknown_id("marker set", entry["marker_set"], marker_sets),
                field=f"subjects[{index}].marker_set",
            )
            for index, entry in enumerate(listed)
            if entry["marker_set"] not in marker_sets
        ]
    errors += _duplicate_errors(
        [e["id"] for e in listed], path, lambda i: f"subjects[{i}].id", "subject"
    )
    errors += _duplicate_errors(
        [e.get("prefix", "") for e in listed],
        path,
        lambda i: f"subjects[{i}].prefix",
        "marker label prefix",
    )
    return errors


def _object_reference_errors(
    listed: Sequence[Mapping[str, Any]], path: Path, objects: Mapping[str, Entry]
) -> list[InputError]:
    errors = [
        error
        for index, entry in enumerate(listed)
        for error in _reference_errors(
            entry["id"], objects, path, f"objects[{index}].id", "object", OBJECTS_DIR
        )
    ]
    ids = [e["id"] for e in listed]
    errors += _duplicate_errors(ids, path, lambda i: f"objects[{i}].id", "object")
    return errors or _label_clash_errors(listed, path, objects)


def _label_clash_errors(
    listed: Sequence[Mapping[str, Any]], path: Path, objects: Mapping[str, ObjectModel]
) -> list[InputError]:
    """Two objects must not share a C3D marker label (prefix + marker name)."""
    owner: dict[str, int] = {}
    errors = []
    for index, entry in enumerate(listed):
        labels = [entry.get("prefix", "") + m.name for m in objects[entry["id"]].markers]
        clash = next((label for label in labels if label in owner), None)
        if clash is not None:
            problem = (
                f"expected marker labels of its own, found {clash!r} also used by "
                f"objects[{owner[clash]}] (give the objects distinct prefixes)"
            )
            errors.append(InputError(path, problem, field=f"objects[{index}].prefix"))
        for label in labels:
            owner.setdefault(label, index)
    return errors


def _dataset_reference_errors(
    doc: Mapping[str, Any], path: Path, info: DatasetInfo
) -> list[InputError]:
    references = (
        ("institution", doc["institution"], [i.id for i in info.institutions]),
        ("project", doc["project"], [p.id for p in info.projects]),
    )
    return [
        InputError(path, unknown_id(what, value, known, f"in {DATASET_FILE}"), field=what)
        for what, value, known in references
        if value not in known
    ]


def _date_errors(text: str, path: Path) -> list[InputError]:
    try:
        date.fromisoformat(text)
    except ValueError:
        return [
            InputError(
                path, f"expected a calendar date as YYYY-MM-DD, found {text!r}", field="date"
            )
        ]
    return []


def resolve_tags(
    terms: Sequence[str], path: Path, resolve_tag: TagResolver | None
) -> tuple[tuple[str, ...], list[InputError]]:
    """The tags' node ids (sorted, unique), an error for each term written twice and for each
    term the resolver rejects."""
    errors = _duplicate_errors(terms, path, lambda i: f"tags[{i}]", "tag")
    if resolve_tag is None:
        return tuple(sorted(set(terms))), errors
    nodes: set[str] = set()
    for index, term in enumerate(terms):
        try:
            nodes.add(resolve_tag(term))
        except InputError as exc:
            errors.append(InputError(path, exc.problem, field=f"tags[{index}]"))
    return tuple(sorted(nodes)), errors


def _motion_file_errors(
    doc: Mapping[str, Any], path: Path, located: Mapping[str, Path | str]
) -> list[InputError]:
    """Files: found (see `locate_listed`), each listed once and not twice in different letter
    case, exactly one C3D, C3D files named .c3d."""
    named = named_files(doc)
    errors = [
        InputError(path, problem, field=n.at)
        for n in named
        if isinstance(problem := located[n.at], str)
    ]
    errors += [
        InputError(path, f"expected a .c3d file, found {short(n.path, 200)}", field=n.at)
        for n in named
        if n.kind == "c3d" and PurePosixPath(n.path).suffix.lower() != ".c3d"
    ]
    return errors + _same_file_errors(named, path, located) + _c3d_count_errors(doc["files"], path)


def _same_file_errors(
    named: Sequence[Named], path: Path, located: Mapping[str, Path | str]
) -> list[InputError]:
    """One error for each file named again: the same file (also through a link), or a path
    that differs from another only in letter case."""
    first: dict[Path | str, Named] = {}
    errors = []
    for entry in named:
        real = located[entry.at]
        again = first.get(real) if isinstance(real, Path) else None
        twin = first.get(_folded(entry.path))
        if again is not None:
            how = "again" if normal_path(again.path) == normal_path(entry.path) else "a link to it"
            problem = f"expected a unique file, found {short(entry.path, 200)} {how} " \
                      f"(first at {again.at})"
        elif twin is not None and normal_path(twin.path) != normal_path(entry.path):
            problem = (
                f"expected a path that differs from {twin.at} ({short(twin.path, 200)}) in more "
                f"than letter case, found {short(entry.path, 200)} (the two collide on "
                "case-insensitive file systems)"
            )
        else:
            if isinstance(real, Path):
                first[real] = entry
            first.setdefault(_folded(entry.path), entry)
            continue
        errors.append(InputError(path, problem, field=entry.at))
    return errors


def _c3d_count_errors(files: Sequence[Mapping[str, Any]], path: Path) -> list[InputError]:
    c3d = [f"files[{i}] ({f['path']!r})" for i, f in enumerate(files) if f["kind"] == "c3d"]
    if len(c3d) == 1:
        return []
    found = f"{len(c3d)}: {', '.join(c3d)}" if c3d else "none"
    problem = (
        f"expected exactly one file of kind 'c3d', found {found} "
        f"(a static trial belongs in subjects[].static_trial)"
    )
    return [InputError(path, problem, field="files")]


def _duplicate_errors(
    values: Sequence[str], path: Path, field_of: Callable[[int], str], what: str
) -> list[InputError]:
    """One error for each repetition of a value that must be unique."""
    first: dict[str, int] = {}
    errors = []
    for index, value in enumerate(values):
        if value in first:
            first_at = field_of(first[value])
            problem = f"expected a unique {what}, found {value!r} again (first at {first_at})"
            errors.append(InputError(path, problem, field=field_of(index)))
        first.setdefault(value, index)
    return errors


def _folded(relative: str) -> str:
    """A path as case-insensitive file systems compare it."""
    return unicodedata.normalize("NFC", normal_path(relative)).casefold()
