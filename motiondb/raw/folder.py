"""The raw dataset folder on disk: its layout, and the files its documents name, confined to it.

A raw dataset is a folder (every field is described in config/schemas/README.md)::

    <root>/
      dataset.yaml                name, version, license, citation, institutions, projects
      subjects/<id>.yaml          one recorded person each; `private:` details are kept apart
      objects/<id>.yaml           rigid objects and environment elements; meshes beside them
      markersets/<id>.yaml        optional: marker sets of the dataset's own
      motions/<id>/motion.yaml    one trial each: subjects, objects, tags, date, files
      motions/<id>/...            its files: exactly one C3D, videos, force, IMU, static trials

A subject's, object's or marker set's id is its file name, a motion's id its folder name.

Raw data is not trusted: every file the loader names is followed through its symbolic links and
must be a regular file inside the raw folder; a motion's file must not be metadata (dataset.yaml,
a motion.yaml, anything in subjects/ or objects/) and must not make another motion's file more
visible than that motion lists it. `MotionFile.source` and `ObjectModel.mesh_source` are those
real paths: later stages open them and never follow a link again. A metadata file is read only
from its home folder (`RawFolder.home`).
"""

from __future__ import annotations

import os
import stat
import unicodedata
from collections.abc import Callable, Mapping, Sequence
from functools import cache, cached_property
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any, NamedTuple

from motiondb.errors import DatasetError, InputError
from motiondb.raw.documents import id_problem, non_finite_errors, read_yaml, schema_errors
from motiondb.raw.messages import (
    did_you_mean,
    file_type,
    os_problem,
    raise_if,
    short,
    unknown_id,
)
from motiondb.raw.records import VISIBILITY_ORDER

DATASET_FILE = "dataset.yaml"
SUBJECTS_DIR = "subjects"
OBJECTS_DIR = "objects"
MOTIONS_DIR = "motions"
MARKERSETS_DIR = "markersets"
MOTION_FILE = "motion.yaml"
DESCRIPTION_FIELDS = ("tags", "comment")
"""The fields of a motion.yaml that say what the motion is and that no stage computes on: the
description (motiondb.raw.description), read apart from the capture, so that editing them
redoes no ingestion and nothing after it."""


class MotionFolders(NamedTuple):
    """The folders below <root>/motions/: the motions (id → real folder, by id) and the folders
    that cannot be motions (name → the problem, by name)."""

    folders: Mapping[str, Path]
    rejected: Mapping[str, InputError]

    @property
    def ids(self) -> tuple[str, ...]:
        """The motion ids, sorted."""
        return tuple(self.folders)


class RawFolder:
    """A raw dataset folder as found on disk: `root` as given, `real` with links resolved."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.real = real_path(root)
        self._listings: dict[str, Mapping[Path, int] | None] = {}

    @cached_property
    def motions(self) -> MotionFolders:
        """The motion folders (see `motion_folders`)."""
        return _motion_folders(self)

    @cached_property
    def _owners(self) -> dict[Path, str]:
        """Real folder → name of the folders below motions/, motions or rejected ones."""
        base = self.root / MOTIONS_DIR
        names = [*self.motions.folders, *self.motions.rejected]
        return {real_path(base / name): name for name in names if (base / name).is_dir()}

    @cached_property
    def areas(self) -> tuple[Path, Path]:
        """The real subjects/ and objects/ folders."""
        return real_path(self.root / SUBJECTS_DIR), real_path(self.root / OBJECTS_DIR)

    def home(self, path: Path) -> Path:
        """The real folder a metadata file (named below `root`) must stay in once links are
        followed: its motion's folder for a motion.yaml, subjects/, objects/ or markersets/ for
        a definition, the raw folder for dataset.yaml."""
        if path.parent.parent == self.root / MOTIONS_DIR:
            return real_path(path.parent)
        subjects, objects = self.areas
        homes = {self.root / SUBJECTS_DIR: subjects, self.root / OBJECTS_DIR: objects,
                 self.root / MARKERSETS_DIR: real_path(self.root / MARKERSETS_DIR)}
        return homes.get(path.parent, self.real)

    def holds(self, path: Path) -> bool:
        """Whether the metadata file `path` is a regular file in its home (see `home`)."""
        try:
            return inside(self, path).is_file()
        except (InputError, OSError):
            return False

    def metadata(self, real: Path) -> str | None:
        """What the file at the real path `real` is when it is metadata of the dataset."""
        subjects, objects = self.areas
        if real == self.real / DATASET_FILE:
            return "the dataset description"
        if real.is_relative_to(subjects):
            return f"a file of {SUBJECTS_DIR}/ (subject details are private)"
        if real.is_relative_to(objects):
            return f"a file of {OBJECTS_DIR}/"
        if real.name == MOTION_FILE:
            return f"a motion description ({MOTION_FILE})"
        return None

    def owner(self, real: Path) -> str | None:
        """The folder below motions/ (a motion or a rejected one) whose real folder holds the
        real path `real`, if any."""
        return next((self._owners[p] for p in real.parents if p in self._owners), None)

    def listing(self, motion_id: str) -> Mapping[Path, int] | None:
        """The files the motion lists (real path → its least visibility's rank in
        VISIBILITY_ORDER); None when its motion.yaml cannot be read."""
        if motion_id not in self._listings:
            self._listings[motion_id] = _listing(self, motion_id)
        return self._listings[motion_id]


def real_path(path: Path) -> Path:
    """`path` with every link resolved."""
    return Path(os.path.realpath(path))


def _listing(raw: RawFolder, motion_id: str) -> Mapping[Path, int] | None:
    folder = raw.root / MOTIONS_DIR / motion_id
    try:
        doc = read_yaml(inside(raw, folder / MOTION_FILE))
    except InputError:
        return None
    ranks: dict[Path, int] = {}
    for named in named_files(doc):
        try:
            real = _locate(raw, folder, named.path, frozenset)
        except InputError:
            continue
        ranks[real] = min(ranks.get(real, named.rank), named.rank)
    return ranks


def inside(raw: RawFolder, path: Path) -> Path:
    """The metadata file `path`, after checking that links keep it in its home (see
    `RawFolder.home`), so that no metadata is read from a data file or from outside."""
    real, home = real_path(path), raw.home(path)
    for area in (raw.real, home):
        if not real.is_relative_to(area):
            raise InputError(path, _outside_problem(raw, area, real))
    return path


def _outside_problem(raw: RawFolder, area: Path, real: Path) -> str:
    where = f"the raw dataset folder {area}" if area == raw.real else area
    return f"expected a file inside {where}, found a link to {real}"


def checked_document(raw: RawFolder, path: Path, schema: str,
                     without: tuple[str, ...] = ()) -> dict[str, Any]:
    """The document in `path` (inside the raw folder), valid against `schema` with finite
    numbers, else DatasetError; its fields `without` are left out unchecked."""
    try:
        doc = read_yaml(inside(raw, path))
    except InputError as exc:
        raise DatasetError([exc]) from None
    if doc is None:
        raise DatasetError([InputError(path, "expected a mapping of fields, found an empty file")])
    if without and isinstance(doc, dict):
        doc = {key: value for key, value in doc.items() if key not in without}
    raise_if(schema_errors(doc, schema, path) or non_finite_errors(doc, path))
    return doc


def read_motion(raw: RawFolder, motion_id: str, capture: bool = False) -> dict[str, Any]:
    """motions/<id>/motion.yaml, checked against its schema (`capture`: without its description,
    DESCRIPTION_FIELDS)."""
    return checked_document(raw, raw.root / MOTIONS_DIR / motion_id / MOTION_FILE, "motion",
                            DESCRIPTION_FIELDS if capture else ())


# --- names in the folder ------------------------------------------------------------------------


def _motion_folders(raw: RawFolder) -> MotionFolders:
    base = raw.root / MOTIONS_DIR
    try:
        with os.scandir(base) as listing:
            entries = [e for e in listing if not e.name.startswith(".")]
    except OSError:
        return MotionFolders({}, {})  # _load_info reports a missing motions/ folder
    names = [e.name for e in entries]
    real_base = real_path(base)
    reals = {e.name: real_path(base / e.name) if e.is_symlink() else real_base / e.name
             for e in entries}
    folders: dict[str, Path] = {}
    claimed: dict[Path, str] = {}
    rejected: dict[str, InputError] = {}
    # Of folders that are one, the real folder is the motion, else a link of the same name.
    for entry in sorted(entries, key=lambda e: (e.is_symlink(), reals[e.name].name != e.name,
                                                e.name)):
        path = base / entry.name / MOTION_FILE
        real = reals[entry.name]
        if not _is_folder(entry):
            if entry.is_symlink():
                problem = f"expected a motion folder, found a link to {real}, which is not one"
                rejected[entry.name] = InputError(base / entry.name, problem)
            continue
        problem = id_problem(entry.name, "the folder name (the motion id)", names)
        if problem is None and not real.is_relative_to(raw.real):
            problem = f"expected a motion folder inside the raw dataset folder {raw.real}, " \
                      f"found a link to {real}"
        if problem is None and real in claimed:
            problem = f"expected a folder of its own, found a link to the folder of motion " \
                      f"{claimed[real]!r}"
        if problem is None:
            folders[entry.name] = real
            claimed[real] = entry.name
        else:
            rejected[entry.name] = InputError(path, problem)
    return MotionFolders(dict(sorted(folders.items())), dict(sorted(rejected.items())))


def _is_folder(entry: os.DirEntry[str]) -> bool:
    try:
        return entry.is_dir()
    except OSError:
        return False


def require_motion(raw: RawFolder, motion_id: str) -> None:
    """DatasetError unless `motion_id` is a motion: the folder's problem, or a suggestion."""
    if motion_id in raw.motions.rejected:
        raise DatasetError([raw.motions.rejected[motion_id]])
    _require_known("motion", motion_id, raw.motions.ids, raw.root / MOTIONS_DIR)


def _require_known(what: str, item_id: str, known: Sequence[str], folder: Path) -> None:
    if item_id not in known:
        raise DatasetError([InputError(folder, unknown_id(what, item_id, known))])


_DEFINED = {SUBJECTS_DIR: "subject", OBJECTS_DIR: "object", MARKERSETS_DIR: "marker set"}


def definitions_in(raw: RawFolder, folder_name: str) -> tuple[list[str], list[InputError]]:
    """Ids of the files <id>.yaml directly in a folder (hidden files skipped), sorted, and the
    problems of files there that look like definitions but are not read."""
    folder = raw.root / folder_name
    try:
        names = sorted(n for n in os.listdir(folder) if not n.startswith("."))
    except OSError:
        return [], []
    what = _DEFINED[folder_name]
    stems = [n.removesuffix(".yaml") for n in names]
    ids, errors = [], []
    for name, stem in zip(names, stems, strict=True):
        suffix = PurePosixPath(name).suffix
        if suffix == ".yaml":
            problem = id_problem(stem, f"the file name (the {what} id)", stems)
            if problem is None:
                ids.append(stem)
            else:
                errors.append(InputError(folder / name, problem))
        elif suffix.lower() in (".yaml", ".yml"):
            problem = f"expected the extension '.yaml', found {name!r} (the file is not read)"
            errors.append(InputError(folder / name, problem))
    return ids, errors


def definition_path(raw: RawFolder, folder_name: str, item_id: str) -> Path:
    """The file of a subject, object or marker set id; DatasetError when there is none."""
    ids, errors = definitions_in(raw, folder_name)
    path = raw.root / folder_name / f"{item_id}.yaml"
    named = [e for e in errors if e.path == str(path)]
    if named:
        raise DatasetError(named)
    _require_known(_DEFINED[folder_name], item_id, ids, raw.root / folder_name)
    return path


def layout_errors(raw: RawFolder) -> list[InputError]:
    """The problems of names in the folder (see `motiondb.raw.planning.layout_problems`)."""
    return [
        *raw.motions.rejected.values(),
        *definitions_in(raw, SUBJECTS_DIR)[1],
        *definitions_in(raw, OBJECTS_DIR)[1],
        *definitions_in(raw, MARKERSETS_DIR)[1],
    ]


# --- files named in documents -------------------------------------------------------------------


def _files_under(folder: Path) -> frozenset[str]:
    """Relative POSIX paths of the files and links below `folder`, links not followed."""
    found = set()
    for parent, _, names in os.walk(folder):
        found.update((Path(parent) / n).relative_to(folder).as_posix() for n in names)
    return frozenset(found)


def _locate(
    raw: RawFolder, folder: Path, relative: str, existing: Callable[[], frozenset[str]]
) -> Path:
    """The real path of the regular file that `relative` names in `folder`, inside the raw
    folder once links are followed; InputError (the problem) otherwise. `existing` lists the
    folder's files for spelling suggestions."""
    problem = _path_problem(relative, folder)
    if problem:
        raise InputError(folder, problem)
    normal = normal_path(relative)
    candidate = folder / normal
    try:
        mode = candidate.stat().st_mode
    except (FileNotFoundError, NotADirectoryError):
        if candidate.is_symlink():
            problem = f"expected an existing file, found a link to {os.readlink(candidate)!r}, " \
                      "which does not exist"
        else:
            problem = (
                f"expected an existing file (relative to {folder}), found no file "
                f"{short(relative, 200)}{did_you_mean(normal, existing())}"
            )
        raise InputError(folder, problem) from None
    except OSError as exc:
        raise InputError(folder, f"expected a readable file, found {os_problem(exc)}") from None
    real = real_path(candidate)
    if not real.is_relative_to(raw.real):
        raise InputError(folder, _outside_problem(raw, raw.real, real))
    if not stat.S_ISREG(mode):
        raise InputError(folder, f"expected a regular file, found {file_type(mode)}")
    return real


def is_data_file(raw: RawFolder, folder: Path, relative: str) -> bool:
    """Whether `relative` names a regular file in `folder`, inside the raw folder, that is not
    metadata."""
    try:
        return raw.metadata(_locate(raw, folder, relative, frozenset)) is None
    except InputError:
        return False


def locate_listed(raw: RawFolder, motion_id: str, doc: Mapping[str, Any]) -> dict[str, Path | str]:
    """The real path of every file the motion names (by field), or the problem with it: it must
    be a regular file inside the raw folder, not metadata, and not more visible than another
    motion that lists it."""
    folder = raw.root / MOTIONS_DIR / motion_id
    existing = cache(lambda: _files_under(folder))
    located: dict[str, Path | str] = {}
    for named in named_files(doc):
        try:
            real = _locate(raw, folder, named.path, existing)
        except InputError as exc:
            located[named.at] = exc.problem
            continue
        what = raw.metadata(real)
        if what is not None:
            shown = real.relative_to(raw.real).as_posix()
            located[named.at] = f"expected a data file, found {shown}, {what}"
        else:
            located[named.at] = _shared_problem(raw, motion_id, real, named) or real
    return located


def _shared_problem(raw: RawFolder, motion_id: str, real: Path, named: Named) -> str | None:
    """A link into another motion's folder must not show more of a file than that motion."""
    owner = raw.owner(real)
    if owner is None or owner == motion_id:
        return None
    shown = real.relative_to(raw.real).as_posix()
    ranks = raw.listing(owner)
    if ranks is None:
        return f"expected a file of a readable motion, found a link to {shown} in motion " \
               f"{owner!r}, whose {MOTION_FILE} cannot be read"
    if real not in ranks or named.rank <= ranks[real]:
        return None
    there = VISIBILITY_ORDER[ranks[real]]
    return (
        f"expected visibility {there!r} or stricter for a link to {shown}, which motion "
        f"{owner!r} lists as {there!r}; found {VISIBILITY_ORDER[named.rank]!r}"
    )


def locate_mesh(raw: RawFolder, relative: str) -> Path | str:
    """The real path of an object's mesh, which must stay in objects/, or the problem."""
    folder = raw.root / OBJECTS_DIR
    try:
        real = _locate(raw, folder, relative, cache(lambda: _files_under(folder)))
    except InputError as exc:
        return exc.problem
    objects = raw.areas[1]
    if not real.is_relative_to(objects):
        return f"expected a mesh file inside {objects}, found a link to {real}"
    if real.parent == objects and real.suffix == ".yaml":
        return f"expected a mesh file, found the object file {real.name}"
    return real


class Named(NamedTuple):
    """A file a motion names: its field, path as written, kind and visibility."""

    at: str
    path: str
    kind: Any
    visibility: Any

    @property
    def rank(self) -> int:
        """Its visibility's rank in VISIBILITY_ORDER (unknown values: the least visible)."""
        return VISIBILITY_ORDER.index(self.visibility) if self.visibility in VISIBILITY_ORDER \
            else 0


def named_files(doc: Any) -> list[Named]:
    """The files and static trials a motion document names, leaving out entries that are not of
    the schema's shape (the schema reports them)."""
    if not isinstance(doc, dict):
        return []
    files = doc.get("files") if isinstance(doc.get("files"), list) else []
    subjects = doc.get("subjects") if isinstance(doc.get("subjects"), list) else []
    named = [
        Named(f"files[{i}].path", f["path"], f.get("kind"), f.get("visibility"))
        for i, f in enumerate(files)
        if isinstance(f, dict) and isinstance(f.get("path"), str)
    ]
    return named + [
        Named(f"subjects[{i}].static_trial", s["static_trial"], "c3d", "internal")
        for i, s in enumerate(subjects)
        if isinstance(s, dict) and isinstance(s.get("static_trial"), str)
    ]


def normal_path(relative: str) -> str:
    """A relative path as written, in its normal form (no '.' parts, no repeated '/')."""
    return PurePosixPath(relative).as_posix()


#: Unicode categories refused in paths: controls, invisible formatting (bidi overrides,
#: zero-width characters), surrogates, line and paragraph separators.
_UNSHOWN_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Zl", "Zp"})


def _path_problem(relative: str, folder: Path) -> str | None:
    """A relative path must be plain text that stays in its folder (the written form only)."""
    shown = short(relative, 200)
    if any(unicodedata.category(c) in _UNSHOWN_CATEGORIES for c in relative):
        return f"expected a path without control or invisible characters, found {shown}"
    if "\\" in relative:
        return f"expected a relative path with '/' separators, found {shown}"
    if PurePosixPath(relative).is_absolute() or PureWindowsPath(relative).drive:
        return f"expected a path relative to {folder}, found the absolute path {shown}"
    if ".." in PurePosixPath(relative).parts:
        return f"expected a path inside {folder}, found {shown} (no '..')"
    return None
