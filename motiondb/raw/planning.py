"""Planning a workflow on a raw dataset, and the real paths of the raw files stages open.

The workflow plans with `motion_folders`, `planned_inputs` and `definition_files`, which never
raise; `published_source` and `motion_source` give a stage the real path of a raw file, checked as
the loader checks it, so that no stage follows a link again.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterable
from pathlib import Path, PurePosixPath
from typing import Any, NamedTuple

from motiondb.errors import DatasetError, InputError
from motiondb.files import sha256 as file_sha256
from motiondb.files import write_atomic
from motiondb.raw.description import capture_digest
from motiondb.raw.documents import is_id, read_yaml
from motiondb.raw.folder import (
    DATASET_FILE,
    MARKERSETS_DIR,
    MOTION_FILE,
    MOTIONS_DIR,
    OBJECTS_DIR,
    SUBJECTS_DIR,
    MotionFolders,
    RawFolder,
    definitions_in,
    inside,
    is_data_file,
    layout_errors,
    locate_listed,
    named_files,
    normal_path,
    read_motion,
    real_path,
    require_motion,
)
from motiondb.raw.messages import file_type, os_problem, short


class PlannedInputs(NamedTuple):
    """What one motion's processing reads, for planning a workflow: paths as named below the raw
    folder, only regular files inside it (the loader reports the rest as problems)."""

    files: tuple[Path, ...]
    """Its listed files and static trials."""
    videos: tuple[Path, ...]
    """Its videos and their blur override files (<video stem>.blur.yaml) that exist."""
    definitions: tuple[Path, ...]
    """The subject, object and marker set files it names (that exist)."""
    capture: str = ""
    """What its motion.yaml says about the capture (motiondb.raw.description.capture_digest):
    ingestion reruns when it changes, not when only the description does."""
    problem: str | None = None
    """Why its motion.yaml cannot be read, when it cannot (ingestion reports every problem)."""
    watched: tuple[Path, ...] = ()
    """Every path whose presence or kind planning looked at: the motion's folder, its
    motion.yaml, the files and definitions it names, the blur override files it would read."""


def motion_folders(root: str | Path) -> MotionFolders:
    """The motions below <root>/motions/ and the folders there that cannot be motions.

    Folders whose name starts with '.' are skipped, and so are files. A folder is a motion when
    its name is an id and it is inside the raw folder once links are followed, and no other
    motion has it (a link to another motion's folder is not a motion); a link that is not to a
    folder is rejected. Never raises (no motions/ folder: none).
    """
    return RawFolder(Path(root)).motions


def layout_problems(root: str | Path) -> list[InputError]:
    """The problems of names in the raw folder, which no loaded file reports: folders below
    motions/ that cannot be motions (`motion_folders`), and files in subjects/ and objects/ that
    look like definitions but are not read (a name that is not an id, an extension other than
    .yaml). `load_dataset` lists them among its problems. Never raises."""
    return layout_errors(RawFolder(Path(root)))


def definition_files(root: str | Path) -> list[Path]:
    """dataset.yaml and the subject and object files the loader reads, as named below `root`,
    sorted; only regular files inside the raw folder. Never raises."""
    raw = RawFolder(Path(root))
    paths = [
        raw.root / folder / f"{item_id}.yaml"
        for folder in (SUBJECTS_DIR, OBJECTS_DIR)
        for item_id in definitions_in(raw, folder)[0]
    ]
    return [p for p in [raw.root / DATASET_FILE, *sorted(paths)] if raw.holds(p)]


def blur_overrides_of(video: PurePosixPath) -> PurePosixPath:
    """Where the manual blur override file of a video (path in its motion folder) lives:
    ``<stem>.blur.yaml`` beside it."""
    return video.with_name(f"{video.stem}.blur.yaml")


def planned_inputs(root: str | Path, motion_id: str) -> PlannedInputs:
    """What the motion `motion_id` reads, as far as its motion.yaml can be read; for planning a
    workflow (see PlannedInputs). Never raises: a motion with problems gets the inputs it can
    name, so that fixing them reruns it."""
    raw = RawFolder(Path(root))
    folder = raw.root / MOTIONS_DIR / motion_id
    problem = None
    try:
        doc = read_yaml(inside(raw, folder / MOTION_FILE))
    except InputError as exc:
        doc, problem = None, str(exc)
    capture = capture_digest(doc, f"{problem} {_status(folder / MOTION_FILE)}")
    named = named_files(doc)
    files = [n for n in named if is_data_file(raw, folder, n.path)]
    overrides = [str(blur_overrides_of(PurePosixPath(normal_path(n.path))))
                 for n in files if n.kind == "video"]
    definitions = [
        raw.root / folder_name / f"{item_id}.yaml"
        for folder_name, item_id in _named_definitions(doc)
    ]
    watched = [folder, folder / MOTION_FILE, *(folder / n.path for n in named),
               *(folder / o for o in overrides), *definitions]
    return PlannedInputs(
        files=tuple(folder / normal_path(n.path) for n in files),
        videos=(
            *(folder / normal_path(n.path) for n in files if n.kind == "video"),
            *(folder / o for o in overrides if is_data_file(raw, folder, o)),
        ),
        definitions=tuple(p for p in definitions if raw.holds(p)),
        capture=capture,
        problem=problem,
        watched=tuple(dict.fromkeys(watched)),
    )


PLAN_FORMAT = 1


class PlanCache:
    """The planned inputs of a dataset's motions kept between plans (a file in the results).

    Planning a motion reads and checks its motion.yaml and the paths it names (about a
    millisecond); a KIT-sized dataset would pay that for every motion on every run. An entry is
    reused while every path it watched (PlannedInputs.watched) has the same status (inode,
    type, size, modification time; of the link and of what it leads to), which any edit, new
    file, removal or relinking changes. Planning only decides which jobs run: every stage
    checks its inputs again when it runs."""

    def __init__(self, root: str | Path, path: str | Path) -> None:
        self.root, self.path = Path(root), Path(path)
        self._entries: dict[str, dict] = {}
        self._seen: dict[str, PlannedInputs] = {}
        self._changed = False
        try:
            doc = json.loads(self.path.read_text(encoding="utf-8"))
            if doc.get("format") == PLAN_FORMAT and doc.get("root") == str(self.root):
                self._entries = doc["motions"]
        except (OSError, ValueError, AttributeError, KeyError):
            pass

    def planned(self, motion_id: str) -> PlannedInputs:
        """The motion's planned inputs, from the cache while its watched paths are unchanged
        (checked once per motion and instance: a plan sees one state of the folder)."""
        if motion_id not in self._seen:
            self._seen[motion_id] = self._plan(motion_id)
        return self._seen[motion_id]

    def _plan(self, motion_id: str) -> PlannedInputs:
        try:
            known = self._cached(self._entries[motion_id])
        except (KeyError, TypeError, ValueError):  # not planned before, or a garbled entry
            known = None
        if known is not None:
            return known
        spec = planned_inputs(self.root, motion_id)
        self._entries[motion_id] = {
            "files": self._names(spec.files), "videos": self._names(spec.videos),
            "definitions": self._names(spec.definitions), "capture": spec.capture,
            "problem": spec.problem, "watched": self._names(spec.watched),
            "stamps": [_stamp(p) for p in spec.watched]}
        self._changed = True
        return spec

    def _cached(self, entry: dict) -> PlannedInputs | None:
        """The planned inputs an entry holds; None when a path it watched changed."""
        root = f"{self.root}{os.sep}"
        if entry["stamps"] != [_stamp(p if os.path.isabs(p) else root + p)
                               for p in entry["watched"]]:
            return None
        watched = tuple(self.root / p for p in entry["watched"])
        return PlannedInputs(
            files=tuple(self.root / p for p in entry["files"]),
            videos=tuple(self.root / p for p in entry["videos"]),
            definitions=tuple(self.root / p for p in entry["definitions"]),
            capture=str(entry["capture"]), problem=entry["problem"], watched=watched)

    def save(self, motion_ids: Iterable[str]) -> None:
        """Keep the entries of ``motion_ids`` (the motions planned) in the file, when any
        entry changed."""
        kept = {m: self._entries[m] for m in sorted(motion_ids) if m in self._entries}
        if not self._changed and kept.keys() == self._entries.keys():
            return
        doc = {"format": PLAN_FORMAT, "root": str(self.root), "motions": kept}
        write_atomic(self.path, json.dumps(doc, separators=(",", ":")) + "\n")
        self._entries, self._changed = kept, False

    def _names(self, paths: Iterable[Path]) -> list[str]:
        """Paths as named below the root (as written, nothing resolved), others whole."""
        prefix = f"{self.root}{os.sep}"
        return [str(p)[len(prefix):] if str(p).startswith(prefix) else str(p) for p in paths]


def _stamp(path: str | Path) -> list[int] | None:
    """A path's status as planning depends on it: the link's and, for a link, its target's."""
    try:
        info = os.lstat(path)
    except (OSError, ValueError):
        return None
    stamp = [info.st_ino, info.st_mode, info.st_size, info.st_mtime_ns]
    if stat.S_ISLNK(info.st_mode):
        try:
            target = os.stat(path)
            stamp += [target.st_ino, target.st_mode, target.st_size, target.st_mtime_ns]
        except (OSError, ValueError):
            stamp.append(-1)
    return stamp


def _status(path: Path) -> tuple[int, int] | None:
    try:
        info = path.stat()
    except OSError:
        return None
    return info.st_size, info.st_mtime_ns


def _named_definitions(doc: Any) -> list[tuple[str, str]]:
    """(folder, id) of the subjects, objects and marker sets a motion document names with valid
    ids (a marker set named may be one of MotionDB's own, with no file in the dataset)."""
    if not isinstance(doc, dict):
        return []
    found = []
    for key, field_name, folder in (("subjects", "id", SUBJECTS_DIR),
                                    ("objects", "id", OBJECTS_DIR),
                                    ("subjects", "marker_set", MARKERSETS_DIR)):
        entries = doc.get(key) if isinstance(doc.get(key), list) else []
        found += [
            (folder, e[field_name])
            for e in entries
            if isinstance(e, dict) and isinstance(e.get(field_name), str)
            and is_id(e[field_name])
        ]
    return list(dict.fromkeys(found))


def published_source(root: str | Path, relative: str | Path, sha256: str | None = None) -> Path:
    """The real path of the raw file at `relative` (below `root`, as the files table writes it
    without ``raw/``) for a stage that publishes it: a regular file inside the raw folder once
    links are followed, with the SHA-256 ingestion recorded when given (a link changed after
    ingestion is caught). Cheaper than `motion_source` (no metadata is read); raises
    InputError naming the file."""
    root = Path(root)
    path = root / relative
    real = real_path(path)
    if not real.is_relative_to(real_path(root)):
        raise InputError(path, f"expected a file inside the raw dataset folder, found a link to "
                               f"{short(str(real), 200)}")
    try:
        mode = os.stat(real).st_mode
    except OSError as exc:
        raise InputError(path, f"expected a readable file: {os_problem(exc)}") from None
    if not stat.S_ISREG(mode):
        raise InputError(path, f"expected a regular file, found {file_type(mode)}")
    if sha256 is not None and file_sha256(real) != sha256:
        raise InputError(path, "changed since it was ingested (its SHA-256 differs); rerun the "
                               "workflow")
    return real


def motion_source(root: str | Path, motion_id: str, relative: str) -> Path:
    """The real path of the file `relative` that a motion lists (a file or static trial),
    checked as `load_motion` checks it: the path later stages open, rather than one they build
    (which would follow links again). Raises DatasetError naming the problem."""
    raw = RawFolder(Path(root))
    require_motion(raw, motion_id)
    doc = read_motion(raw, motion_id)
    path = raw.root / MOTIONS_DIR / motion_id / MOTION_FILE
    named = next(
        (n for n in named_files(doc) if normal_path(n.path) == normal_path(relative)), None
    )
    if named is None:
        problem = f"expected a file the motion lists, found {short(relative, 200)}"
        raise DatasetError([InputError(path, problem)])
    located = locate_listed(raw, motion_id, doc)[named.at]
    if isinstance(located, str):
        raise DatasetError([InputError(path, located, field=named.at)])
    return located
