"""The raw dataset: its folder layout, and a loader that validates it with precise messages.

A raw dataset is a folder (every field is described in config/schemas/README.md)::

    <root>/
      dataset.yaml                name, version, license, citation, institutions, projects
      subjects/<id>.yaml          one recorded person each; `private:` details are kept apart
      objects/<id>.yaml           rigid objects and environment elements; meshes beside them
      motions/<id>/motion.yaml    one trial each: subjects, objects, tags, date, files
      motions/<id>/...            its files: exactly one C3D, videos, force, IMU, static trials

Ids (subjects, objects, motions, institutions, projects) are slugs; a subject's or object's id
is its file name, a motion's id its folder name. Each YAML file is checked against its JSON
Schema in config/schemas/ (Draft 2020-12), then against the rest of the dataset (references,
files on disk, plausibility). Every problem reads "<file>: <field>: expected ..., found ...",
the field being a JSON path such as ``subjects[1].marker_set``; unknown ids and file names come
with a "did you mean" suggestion.

Raw data is not trusted: every file the loader names is followed through its symbolic links and
must be a regular file inside the raw folder; a motion's file must not be metadata (dataset.yaml,
a motion.yaml, anything in subjects/ or objects/) and must not make another motion's file more
visible than that motion lists it. `MotionFile.source` and `ObjectModel.mesh_source` are those
real paths: later stages open them and never follow a link again. YAML files are read within
limits (`MAX_YAML_BYTES`, `MAX_YAML_NODES` counting every use of an alias, `MAX_YAML_DEPTH`), so
that no file can hang, exhaust or crash the loader.

Loaded values are in SI units, named by suffix: ``_m`` metres (the anthropometric measurements,
written in millimetres, are converted), ``_kg`` kilograms, ``_s`` seconds; ages in years.

A problem in one file never hides the others: `load_dataset` keeps the valid motions and lists
every rejected file, and every folder that cannot be a motion, in `RawDataset.problems`; a motion
that names a rejected subject or object is rejected too. Only a root without a valid
dataset.yaml, subjects/ or motions/ is fatal. `public_dict()` of every record leaves out private
subject details and local paths. The workflow plans with `motion_folders` and `planned_inputs`,
which never raise.
"""

from __future__ import annotations

import difflib
import errno
import json
import math
import os
import re
import stat
import sys
import unicodedata
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields
from datetime import date
from functools import cache, cached_property
from pathlib import Path, PurePosixPath, PureWindowsPath
from types import MappingProxyType
from typing import Any, ClassVar, Literal, NamedTuple, TypeVar

import jsonschema
import numpy as np
import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.cyaml import CParser
from yaml.resolver import Resolver

from motiondb.errors import DatasetError, InputError
from motiondb.files import sha256 as file_sha256
from motiondb.resources import SCHEMA_DIR

DATASET_FILE = "dataset.yaml"
SUBJECTS_DIR = "subjects"
OBJECTS_DIR = "objects"
MOTIONS_DIR = "motions"
MARKERSETS_DIR = "markersets"
MOTION_FILE = "motion.yaml"

HEIGHT_RANGE_M = (0.5, 2.5)
MASS_RANGE_KG = (10.0, 300.0)
#: Shortest plausible manual measurement; anything shorter was most likely written in metres.
MIN_MEASUREMENT_MM = 10.0
#: Markers of an object must span a plane to this tolerance (metres) to define its pose.
MARKER_PLANE_TOLERANCE_M = 1e-3

#: Largest metadata file read (bytes); hand-written metadata is a few kilobytes.
MAX_YAML_BYTES = 1 << 20
#: Most values (scalars, lists, mappings) in one YAML document, counting an alias as the values
#: it repeats: this bounds the work of every later step (a "billion laughs" file has 10⁹).
MAX_YAML_NODES = 20_000
#: Deepest nesting of lists and mappings in one YAML document, aliases expanded.
MAX_YAML_DEPTH = 32
#: Candidates beyond which file names get no spelling suggestions (difflib is quadratic).
MAX_SUGGESTION_CANDIDATES = 2_000

Sex = Literal["female", "male", "other", "unknown"]
ObjectKind = Literal["manipulated", "environment"]
FileKind = Literal["c3d", "video", "force", "imu", "other"]
Visibility = Literal["public", "protected", "internal"]
TagResolver = Callable[[str], str]

#: Visibilities from the least to the most visible.
VISIBILITY_ORDER: tuple[Visibility, ...] = ("internal", "protected", "public")

_INTERNAL = MappingProxyType({"public": False})  # field metadata: left out of public_dict()
_T = TypeVar("_T")


# --- records ------------------------------------------------------------------------------------


class _Record:
    """Mixin for the frozen dataclasses below: a JSON-ready view without internal fields."""

    def public_dict(self) -> dict[str, Any]:
        """The public fields as plain JSON values (no private details, no local paths)."""
        return {
            f.name: _public_value(getattr(self, f.name))
            for f in fields(self)  # type: ignore[arg-type]
            if f.metadata.get("public", True)
        }


def _public_value(value: Any) -> Any:
    if isinstance(value, _Record):
        return value.public_dict()
    if isinstance(value, tuple):
        return [_public_value(item) for item in value]
    if isinstance(value, date):
        return value.isoformat()
    return value


@dataclass(frozen=True)
class Institution(_Record):
    """An institution that recorded motions; `country` is an ISO 3166-1 alpha-2 code."""

    id: str
    name: str
    country: str


@dataclass(frozen=True)
class Project(_Record):
    """A recording project, run by the institution with id `institution`."""

    id: str
    name: str
    institution: str


@dataclass(frozen=True)
class Citation(_Record):
    """How to cite the dataset: plain text and an optional bare DOI."""

    text: str
    doi: str | None = None


@dataclass(frozen=True)
class DatasetInfo(_Record):
    """The contents of dataset.yaml."""

    name: str
    version: str
    license: str
    citation: Citation
    institutions: tuple[Institution, ...]
    projects: tuple[Project, ...]
    description: str | None = None
    homepage: str | None = None


@dataclass(frozen=True)
class Anthropometrics(_Record):
    """The 25 manual measurements of the KIT database, in metres; None when not measured."""

    total_leg_m: float | None = None
    thigh_m: float | None = None
    shank_m: float | None = None
    foot_shank_m: float | None = None
    foot_m: float | None = None
    pelvis_m: float | None = None
    pelvis_width_m: float | None = None
    trunk_m: float | None = None
    abdomen_m: float | None = None
    thorax_m: float | None = None
    thorax_abdomen_m: float | None = None
    head_neck_m: float | None = None
    shoulder_m: float | None = None
    shoulder_offset_m: float | None = None
    upper_arm_m: float | None = None
    forearm_m: float | None = None
    forearm_hand_m: float | None = None
    total_arm_m: float | None = None
    hand_m: float | None = None
    hand_length_m: float | None = None
    hand_width_m: float | None = None
    wrist_width_m: float | None = None
    elbow_width_m: float | None = None
    knee_width_m: float | None = None
    ankle_width_m: float | None = None


#: Names of the measurements as written in subject files (in millimetres), in schema order.
ANTHROPOMETRIC_NAMES = tuple(f.name.removesuffix("_m") for f in fields(Anthropometrics))


@dataclass(frozen=True)
class Subject(_Record):
    """A recorded person. `private` (name, contact, ...) is never shown or published."""

    id: str
    sex: Sex
    height_m: float
    mass_kg: float
    age_years: float | None = None
    anthropometrics: Anthropometrics = Anthropometrics()
    private: Mapping[str, Any] = field(
        default_factory=lambda: MappingProxyType({}), repr=False, hash=False, metadata=_INTERNAL
    )


@dataclass(frozen=True)
class ObjectMarker(_Record):
    """A marker of an object model, at `position_m` in the object frame."""

    name: str
    position_m: tuple[float, float, float]


@dataclass(frozen=True)
class ObjectModel(_Record):
    """A rigid object or environment element; `mesh` is relative to the objects/ folder."""

    id: str
    label: str
    kind: ObjectKind
    markers: tuple[ObjectMarker, ...]
    mesh: str
    mesh_source: Path = field(metadata=_INTERNAL)
    mass_kg: float | None = None
    description: str | None = None


@dataclass(frozen=True)
class MotionFile(_Record):
    """A file of a motion; `path` is relative to the motion folder, `source` is where it is.

    `sync_offset_s` relates the file's clock to the motion's (C3D) clock:
    t_file = t_c3d + sync_offset_s (positive: the capture started that long after the file did;
    the convention of :mod:`motiondb.media.video`). Required for videos, optional for other non-C3D
    files.
    """

    path: str
    kind: FileKind
    visibility: Visibility
    source: Path = field(metadata=_INTERNAL)
    sync_offset_s: float | None = None
    camera: str | None = None


@dataclass(frozen=True)
class MotionSubject(_Record):
    """A subject in a motion: its marker set, C3D label prefix and optional static trial."""

    id: str
    marker_set: str
    prefix: str = ""
    static_trial: MotionFile | None = None


@dataclass(frozen=True)
class MotionObject(_Record):
    """An object in a motion, with the prefix of its marker labels in the C3D file."""

    id: str
    prefix: str = ""


@dataclass(frozen=True)
class MotionSpec(_Record):
    """The contents of motions/<id>/motion.yaml, checked against the dataset.

    `tags` are the node ids returned by the tag resolver (the terms as written when no resolver
    was given), sorted and without duplicates. Static trials are internal processing inputs.
    """

    id: str
    date: date
    institution: str
    project: str
    subjects: tuple[MotionSubject, ...]
    objects: tuple[MotionObject, ...]
    tags: tuple[str, ...]
    files: tuple[MotionFile, ...]
    folder: Path = field(metadata=_INTERNAL)
    comment: str | None = None

    @property
    def c3d(self) -> MotionFile:
        """The motion's one C3D file."""
        return next(f for f in self.files if f.kind == "c3d")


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


class MotionFolders(NamedTuple):
    """The folders below <root>/motions/: the motions (id → real folder, by id) and the folders
    that cannot be motions (name → the problem, by name)."""

    folders: Mapping[str, Path]
    rejected: Mapping[str, InputError]

    @property
    def ids(self) -> tuple[str, ...]:
        """The motion ids, sorted."""
        return tuple(self.folders)


class PlannedInputs(NamedTuple):
    """What one motion's processing reads, for planning a workflow: paths as named below the raw
    folder, only regular files inside it (the loader reports the rest as problems)."""

    files: tuple[Path, ...]
    """Its listed files and static trials."""
    videos: tuple[Path, ...]
    """Its videos and their blur override files (<video stem>.blur.yaml) that exist."""
    definitions: tuple[Path, ...]
    """The subject, object and marker set files it names (that exist)."""


@dataclass(frozen=True)
class RawDataset(_Record):
    """A loaded raw dataset: the valid records, sorted by id, and the rejected files' problems."""

    root: Path = field(metadata=_INTERNAL)
    info: DatasetInfo
    subjects: tuple[Subject, ...]
    objects: tuple[ObjectModel, ...]
    motions: tuple[MotionSpec, ...]
    problems: tuple[Problem, ...] = field(default=(), metadata=_INTERNAL)

    def subject(self, subject_id: str) -> Subject:
        """The valid subject with this id (KeyError if there is none)."""
        return _by_id(self.subjects, subject_id)

    def object_model(self, object_id: str) -> ObjectModel:
        """The valid object with this id (KeyError if there is none)."""
        return _by_id(self.objects, object_id)


_Identified = TypeVar("_Identified", Subject, ObjectModel)


def _by_id(records: Iterable[_Identified], record_id: str) -> _Identified:
    for record in records:
        if record.id == record_id:
            return record
    raise KeyError(record_id)


# --- public API ---------------------------------------------------------------------------------


def load_dataset(
    root: str | Path,
    *,
    resolve_tag: TagResolver | None = None,
    marker_sets: Collection[str] | None = None,
) -> RawDataset:
    """Load and check the whole raw dataset at `root`.

    `resolve_tag` maps a tag term to its node id, raising InputError for unknown terms (None:
    tags are not checked); `marker_sets` are the known marker set names (None: not checked).
    Raises DatasetError only when the dataset as a whole is unusable.
    """
    root = Path(root)
    info = _load_info(root)
    raw = _Raw(root)
    context = _Context(
        info=info,
        subjects=_load_all(raw, SUBJECTS_DIR, _subject_file),
        objects=_load_all(raw, OBJECTS_DIR, _object_file),
        resolve_tag=resolve_tag,
        marker_sets=marker_sets,
    )
    errors = [*_layout_errors(raw), *context.dependency_errors()]
    motions: list[MotionSpec] = []
    for motion_id in raw.motions.folders:
        try:
            motions.append(_checked_motion(raw, motion_id, _read_motion(raw, motion_id), context))
        except DatasetError as exc:
            errors.extend(exc.errors)
    return RawDataset(
        root=root,
        info=info,
        subjects=_valid(context.subjects, Subject),
        objects=_valid(context.objects, ObjectModel),
        motions=tuple(motions),
        problems=tuple(sorted((Problem.of(e) for e in errors), key=lambda p: p.path)),
    )


def load_motion(
    root: str | Path,
    motion_id: str,
    *,
    resolve_tag: TagResolver | None = None,
    marker_sets: Collection[str] | None = None,
) -> MotionSpec:
    """Load and check one motion, reading only the subjects and objects it names.

    Raises DatasetError listing every problem of the motion and of the files it depends on.
    """
    root = Path(root)
    info = _load_info(root)
    raw = _Raw(root)
    _require_motion(raw, motion_id)
    doc = _read_motion(raw, motion_id)
    context = _Context(
        info=info,
        subjects=_load_some(raw, SUBJECTS_DIR, [s["id"] for s in doc["subjects"]], _subject_file),
        objects=_load_some(raw, OBJECTS_DIR, [o["id"] for o in doc.get("objects", [])],
                           _object_file),
        resolve_tag=resolve_tag,
        marker_sets=marker_sets,
    )
    try:
        return _checked_motion(raw, motion_id, doc, context)
    except DatasetError as exc:
        raise DatasetError([*exc.errors, *context.dependency_errors()]) from None


def load_marker_set_documents(
    root: str | Path,
) -> dict[str, tuple[Path, dict[str, Any]] | DatasetError]:
    """The raw dataset's own marker set files (``markersets/<id>.yaml``) by id, each checked
    against its schema: (path, document), or the DatasetError listing its problems ({} without
    the folder; :mod:`motiondb.body.markersets` places the markers on the model)."""
    raw = _Raw(Path(root))
    found: dict[str, tuple[Path, dict[str, Any]] | DatasetError] = {}
    for set_id in _definitions(raw, MARKERSETS_DIR)[0]:
        path = raw.root / MARKERSETS_DIR / f"{set_id}.yaml"
        try:
            found[set_id] = (path, _checked_document(raw, path, "markerset"))
        except DatasetError as exc:
            found[set_id] = exc
    return found


def load_dataset_info(root: str | Path) -> DatasetInfo:
    """Load and check dataset.yaml; raises DatasetError listing its problems."""
    return _load_info(Path(root))


def load_subject(root: str | Path, subject_id: str) -> Subject:
    """Load and check one subject file; raises DatasetError listing its problems."""
    raw = _Raw(Path(root))
    return _subject_file(raw, _definition_path(raw, SUBJECTS_DIR, subject_id))


def load_object(root: str | Path, object_id: str) -> ObjectModel:
    """Load and check one object file and its mesh; raises DatasetError listing its problems."""
    raw = _Raw(Path(root))
    return _object_file(raw, _definition_path(raw, OBJECTS_DIR, object_id))


def validate_dataset(
    root: str | Path,
    *,
    resolve_tag: TagResolver | None = None,
    marker_sets: Collection[str] | None = None,
) -> list[str]:
    """Every problem of the raw dataset at `root` as a message, sorted by file; [] if valid."""
    try:
        dataset = load_dataset(root, resolve_tag=resolve_tag, marker_sets=marker_sets)
    except DatasetError as exc:
        return [str(error) for error in exc.errors]
    return [problem.message for problem in dataset.problems]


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


def motion_folders(root: str | Path) -> MotionFolders:
    """The motions below <root>/motions/ and the folders there that cannot be motions.

    Folders whose name starts with '.' are skipped, and so are files. A folder is a motion when
    its name is an id and it is inside the raw folder once links are followed, and no other
    motion has it (a link to another motion's folder is not a motion); a link that is not to a
    folder is rejected. Never raises (no motions/ folder: none).
    """
    return _Raw(Path(root)).motions


def layout_problems(root: str | Path) -> list[InputError]:
    """The problems of names in the raw folder, which no loaded file reports: folders below
    motions/ that cannot be motions (`motion_folders`), and files in subjects/ and objects/ that
    look like definitions but are not read (a name that is not an id, an extension other than
    .yaml). `load_dataset` lists them among its problems. Never raises."""
    return _layout_errors(_Raw(Path(root)))


def definition_files(root: str | Path) -> list[Path]:
    """dataset.yaml and the subject and object files the loader reads, as named below `root`,
    sorted; only regular files inside the raw folder. Never raises."""
    raw = _Raw(Path(root))
    paths = [
        raw.root / folder / f"{item_id}.yaml"
        for folder in (SUBJECTS_DIR, OBJECTS_DIR)
        for item_id in _definitions(raw, folder)[0]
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
    raw = _Raw(Path(root))
    folder = raw.root / MOTIONS_DIR / motion_id
    try:
        doc = read_yaml(_inside(raw, folder / MOTION_FILE))
    except InputError:
        doc = None
    named = _named_files(doc)
    files = [n for n in named if _is_data_file(raw, folder, n.path)]
    overrides = [str(blur_overrides_of(PurePosixPath(_normal(n.path))))
                 for n in files if n.kind == "video"]
    definitions = [
        raw.root / folder_name / f"{item_id}.yaml"
        for folder_name, item_id in _named_definitions(doc)
    ]
    return PlannedInputs(
        files=tuple(folder / _normal(n.path) for n in files),
        videos=(
            *(folder / _normal(n.path) for n in files if n.kind == "video"),
            *(folder / o for o in overrides if _is_data_file(raw, folder, o)),
        ),
        definitions=tuple(p for p in definitions if raw.holds(p)),
    )


def published_source(root: str | Path, relative: str | Path, sha256: str | None = None) -> Path:
    """The real path of the raw file at `relative` (below `root`, as the files table writes it
    without ``raw/``) for a stage that publishes it: a regular file inside the raw folder once
    links are followed, with the SHA-256 ingestion recorded when given (a link changed after
    ingestion is caught). Cheaper than `motion_source` (no metadata is read); raises
    InputError naming the file."""
    root = Path(root)
    path = root / relative
    real = _real(path)
    if not real.is_relative_to(_real(root)):
        raise InputError(path, f"expected a file inside the raw dataset folder, found a link to "
                               f"{_short(str(real), 200)}")
    try:
        mode = os.stat(real).st_mode
    except OSError as exc:
        raise InputError(path, f"expected a readable file: {_os_problem(exc)}") from None
    if not stat.S_ISREG(mode):
        raise InputError(path, f"expected a regular file, found {_file_type(mode)}")
    if sha256 is not None and file_sha256(real) != sha256:
        raise InputError(path, "changed since it was ingested (its SHA-256 differs); rerun the "
                               "workflow")
    return real


def motion_source(root: str | Path, motion_id: str, relative: str) -> Path:
    """The real path of the file `relative` that a motion lists (a file or static trial),
    checked as `load_motion` checks it: the path later stages open, rather than one they build
    (which would follow links again). Raises DatasetError naming the problem."""
    raw = _Raw(Path(root))
    _require_motion(raw, motion_id)
    doc = _read_motion(raw, motion_id)
    path = raw.root / MOTIONS_DIR / motion_id / MOTION_FILE
    named = next((n for n in _named_files(doc) if _normal(n.path) == _normal(relative)), None)
    if named is None:
        problem = f"expected a file the motion lists, found {_short(relative, 200)}"
        raise DatasetError([InputError(path, problem)])
    located = _locate_listed(raw, motion_id, doc)[named.at]
    if isinstance(located, str):
        raise DatasetError([InputError(path, located, field=named.at)])
    return located


def read_yaml(path: Path) -> Any:
    """The YAML document in the regular file `path`, read within the limits (MAX_YAML_BYTES,
    MAX_YAML_NODES, MAX_YAML_DEPTH, integers a float can hold, no tags but ``!!str``);
    InputError naming the file, and the line when known, for anything else. Never blocks (a
    FIFO is refused, not read)."""
    text = _utf8(path, _read_bytes(path))
    try:
        return yaml.load(text, Loader=_YamlLoader)
    except yaml.YAMLError as exc:
        raise InputError(path, _yaml_problem(exc, text)) from None


# --- the raw folder on disk (the only I/O) ------------------------------------------------------


class _Raw:
    """A raw dataset folder as found on disk: `root` as given, `real` with links resolved."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.real = _real(root)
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
        return {_real(base / name): name for name in names if (base / name).is_dir()}

    @cached_property
    def areas(self) -> tuple[Path, Path]:
        """The real subjects/ and objects/ folders."""
        return _real(self.root / SUBJECTS_DIR), _real(self.root / OBJECTS_DIR)

    def home(self, path: Path) -> Path:
        """The real folder a metadata file (named below `root`) must stay in once links are
        followed: its motion's folder for a motion.yaml, subjects/, objects/ or markersets/ for
        a definition, the raw folder for dataset.yaml."""
        if path.parent.parent == self.root / MOTIONS_DIR:
            return _real(path.parent)
        subjects, objects = self.areas
        homes = {self.root / SUBJECTS_DIR: subjects, self.root / OBJECTS_DIR: objects,
                 self.root / MARKERSETS_DIR: _real(self.root / MARKERSETS_DIR)}
        return homes.get(path.parent, self.real)

    def holds(self, path: Path) -> bool:
        """Whether the metadata file `path` is a regular file in its home (see `home`)."""
        try:
            return _inside(self, path).is_file()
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


def _real(path: Path) -> Path:
    return Path(os.path.realpath(path))


def _listing(raw: _Raw, motion_id: str) -> Mapping[Path, int] | None:
    folder = raw.root / MOTIONS_DIR / motion_id
    try:
        doc = read_yaml(_inside(raw, folder / MOTION_FILE))
    except InputError:
        return None
    ranks: dict[Path, int] = {}
    for named in _named_files(doc):
        try:
            real = _locate(raw, folder, named.path, frozenset)
        except InputError:
            continue
        ranks[real] = min(ranks.get(real, named.rank), named.rank)
    return ranks


def _inside(raw: _Raw, path: Path) -> Path:
    """The metadata file `path`, after checking that links keep it in its home (see
    `_Raw.home`), so that no metadata is read from a data file or from outside."""
    real, home = _real(path), raw.home(path)
    for area in (raw.real, home):
        if not real.is_relative_to(area):
            raise InputError(path, _outside_problem(raw, area, real))
    return path


def _outside_problem(raw: _Raw, area: Path, real: Path) -> str:
    where = f"the raw dataset folder {area}" if area == raw.real else area
    return f"expected a file inside {where}, found a link to {real}"


def _read_bytes(path: Path) -> bytes:
    """The bytes of the regular file `path`, at most MAX_YAML_BYTES; opened without blocking."""
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0)
    try:
        descriptor = os.open(path, flags)
    except FileNotFoundError:
        raise InputError(path, "expected a file here, found none") from None
    except OSError as exc:
        raise InputError(path, f"expected a readable file, found {_os_problem(exc)}") from None
    try:
        mode = os.fstat(descriptor).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(path, f"expected a regular file, found {_file_type(mode)}")
        with os.fdopen(descriptor, "rb", closefd=False) as handle:
            data = handle.read(MAX_YAML_BYTES + 1)
    finally:
        os.close(descriptor)
    if len(data) > MAX_YAML_BYTES:
        raise InputError(
            path, f"expected a metadata file of at most {MAX_YAML_BYTES} bytes, found a larger one"
        )
    return data


def _utf8(path: Path, data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - data.rfind(b"\n", 0, exc.start)
        problem = (
            f"expected UTF-8 text, found the byte 0x{data[exc.start]:02x} at line {line}, column "
            f"{column} (save the file as UTF-8)"
        )
        raise InputError(path, problem) from None


def _os_problem(exc: OSError) -> str:
    if exc.errno == errno.ELOOP:
        return "a loop of symbolic links"
    return (exc.strerror or type(exc).__name__).lower()


def _file_type(mode: int) -> str:
    kinds = (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "a special file")


def _motion_folders(raw: _Raw) -> MotionFolders:
    base = raw.root / MOTIONS_DIR
    try:
        with os.scandir(base) as listing:
            entries = [e for e in listing if not e.name.startswith(".")]
    except OSError:
        return MotionFolders({}, {})  # _load_info reports a missing motions/ folder
    names = [e.name for e in entries]
    real_base = _real(base)
    reals = {e.name: _real(base / e.name) if e.is_symlink() else real_base / e.name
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
        problem = _id_problem(entry.name, "the folder name (the motion id)", names)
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


def _require_motion(raw: _Raw, motion_id: str) -> None:
    """DatasetError unless `motion_id` is a motion: the folder's problem, or a suggestion."""
    if motion_id in raw.motions.rejected:
        raise DatasetError([raw.motions.rejected[motion_id]])
    _require_known("motion", motion_id, raw.motions.ids, raw.root / MOTIONS_DIR)


_DEFINED = {SUBJECTS_DIR: "subject", OBJECTS_DIR: "object", MARKERSETS_DIR: "marker set"}


def _definitions(raw: _Raw, folder_name: str) -> tuple[list[str], list[InputError]]:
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
            problem = _id_problem(stem, f"the file name (the {what} id)", stems)
            if problem is None:
                ids.append(stem)
            else:
                errors.append(InputError(folder / name, problem))
        elif suffix.lower() in (".yaml", ".yml"):
            problem = f"expected the extension '.yaml', found {name!r} (the file is not read)"
            errors.append(InputError(folder / name, problem))
    return ids, errors


def _definition_path(raw: _Raw, folder_name: str, item_id: str) -> Path:
    """The file of a subject, object or marker set id; DatasetError when there is none."""
    ids, errors = _definitions(raw, folder_name)
    path = raw.root / folder_name / f"{item_id}.yaml"
    named = [e for e in errors if e.path == str(path)]
    if named:
        raise DatasetError(named)
    _require_known(_DEFINED[folder_name], item_id, ids, raw.root / folder_name)
    return path


def _layout_errors(raw: _Raw) -> list[InputError]:
    return [
        *raw.motions.rejected.values(),
        *_definitions(raw, SUBJECTS_DIR)[1],
        *_definitions(raw, OBJECTS_DIR)[1],
        *_definitions(raw, MARKERSETS_DIR)[1],
    ]


def _files_under(folder: Path) -> frozenset[str]:
    """Relative POSIX paths of the files and links below `folder`, links not followed."""
    found = set()
    for parent, _, names in os.walk(folder):
        found.update((Path(parent) / n).relative_to(folder).as_posix() for n in names)
    return frozenset(found)


def _locate(
    raw: _Raw, folder: Path, relative: str, existing: Callable[[], frozenset[str]]
) -> Path:
    """The real path of the regular file that `relative` names in `folder`, inside the raw
    folder once links are followed; InputError (the problem) otherwise. `existing` lists the
    folder's files for spelling suggestions."""
    problem = _path_problem(relative, folder)
    if problem:
        raise InputError(folder, problem)
    normal = _normal(relative)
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
                f"{_short(relative, 200)}{_did_you_mean(normal, existing())}"
            )
        raise InputError(folder, problem) from None
    except OSError as exc:
        raise InputError(folder, f"expected a readable file, found {_os_problem(exc)}") from None
    real = _real(candidate)
    if not real.is_relative_to(raw.real):
        raise InputError(folder, _outside_problem(raw, raw.real, real))
    if not stat.S_ISREG(mode):
        raise InputError(folder, f"expected a regular file, found {_file_type(mode)}")
    return real


def _is_data_file(raw: _Raw, folder: Path, relative: str) -> bool:
    try:
        return raw.metadata(_locate(raw, folder, relative, frozenset)) is None
    except InputError:
        return False


def _locate_listed(raw: _Raw, motion_id: str, doc: Mapping[str, Any]) -> dict[str, Path | str]:
    """The real path of every file the motion names (by field), or the problem with it: it must
    be a regular file inside the raw folder, not metadata, and not more visible than another
    motion that lists it."""
    folder = raw.root / MOTIONS_DIR / motion_id
    existing = cache(lambda: _files_under(folder))
    located: dict[str, Path | str] = {}
    for named in _named_files(doc):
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


def _shared_problem(raw: _Raw, motion_id: str, real: Path, named: _Named) -> str | None:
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


def _locate_mesh(raw: _Raw, relative: str) -> Path | str:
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


class _Named(NamedTuple):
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


def _named_files(doc: Any) -> list[_Named]:
    """The files and static trials a motion document names, leaving out entries that are not of
    the schema's shape (the schema reports them)."""
    if not isinstance(doc, dict):
        return []
    files = doc.get("files") if isinstance(doc.get("files"), list) else []
    subjects = doc.get("subjects") if isinstance(doc.get("subjects"), list) else []
    named = [
        _Named(f"files[{i}].path", f["path"], f.get("kind"), f.get("visibility"))
        for i, f in enumerate(files)
        if isinstance(f, dict) and isinstance(f.get("path"), str)
    ]
    return named + [
        _Named(f"subjects[{i}].static_trial", s["static_trial"], "c3d", "internal")
        for i, s in enumerate(subjects)
        if isinstance(s, dict) and isinstance(s.get("static_trial"), str)
    ]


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
            and _is_id(e[field_name])
        ]
    return list(dict.fromkeys(found))


def _require_folder(folder: Path, expected: str) -> None:
    if not folder.is_dir():
        raise DatasetError([InputError(folder, f"expected {expected}, found no folder")])


def _load_info(root: Path) -> DatasetInfo:
    """dataset.yaml, checked, after checking that `root` has the raw dataset layout."""
    _require_folder(root, "a raw dataset folder")
    path = root / DATASET_FILE
    doc = _checked_document(_Raw(root), path, "dataset")
    _raise_if(_info_errors(doc, path))
    _require_folder(root / SUBJECTS_DIR, "a folder of subject files <id>.yaml")
    _require_folder(root / MOTIONS_DIR, "a folder of motion folders <id>/motion.yaml")
    return _info_from(doc)


def _subject_file(raw: _Raw, path: Path) -> Subject:
    doc = _checked_document(raw, path, "subject")
    _raise_if(_subject_errors(doc, path))
    return _subject_from(path.stem, doc)


def _object_file(raw: _Raw, path: Path) -> ObjectModel:
    doc = _checked_document(raw, path, "object")
    mesh = _locate_mesh(raw, doc["mesh"])
    errors = _object_errors(doc, path)
    if isinstance(mesh, str):
        raise DatasetError([InputError(path, mesh, field="mesh"), *errors])
    _raise_if(errors)
    return _object_from(path.stem, doc, mesh)


def _read_motion(raw: _Raw, motion_id: str) -> dict[str, Any]:
    """motions/<id>/motion.yaml, checked against its schema."""
    return _checked_document(raw, raw.root / MOTIONS_DIR / motion_id / MOTION_FILE, "motion")


def _checked_motion(
    raw: _Raw, motion_id: str, doc: Mapping[str, Any], context: _Context
) -> MotionSpec:
    """The motion `doc` describes, checked against the files on disk and `context`."""
    path = raw.root / MOTIONS_DIR / motion_id / MOTION_FILE
    located = _locate_listed(raw, motion_id, doc)
    return _motion(doc, path, raw.motions.folders[motion_id], located, context)


_Entry = Any  # a loaded record, the DatasetError that rejected its file, or None (not loaded)


def _load_all(raw: _Raw, folder: str, load: Callable[[_Raw, Path], Any]) -> dict[str, _Entry]:
    """Every definition in `folder`, loaded or rejected."""
    return _load_some(raw, folder, _definitions(raw, folder)[0], load)


def _load_some(
    raw: _Raw, folder: str, ids: Iterable[str], load: Callable[[_Raw, Path], Any]
) -> dict[str, _Entry]:
    """Every definition in `folder`: those in `ids` loaded or rejected, the others None."""
    entries: dict[str, _Entry] = dict.fromkeys(_definitions(raw, folder)[0])
    for item_id in sorted(set(ids) & set(entries)):
        try:
            entries[item_id] = load(raw, raw.root / folder / f"{item_id}.yaml")
        except DatasetError as exc:
            entries[item_id] = exc
    return entries


# --- YAML within limits -------------------------------------------------------------------------


class _Refused(yaml.MarkedYAMLError):
    """A YAML document beyond the loader's limits; `problem` reads "expected ..., found ..."."""


class _YamlLoader(Composer, CParser, SafeConstructor, Resolver):
    """Safe YAML (libyaml's parser) that keeps dates as text (the schemas check them), rejects
    duplicate keys, and stays within MAX_YAML_NODES and MAX_YAML_DEPTH, aliases expanded."""

    yaml_implicit_resolvers: ClassVar[dict[str, list[tuple[str, re.Pattern[str]]]]] = {
        first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:timestamp"]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream: str) -> None:
        CParser.__init__(self, stream)
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)
        self._depth = 0
        self._nodes = 0
        self._extent: dict[int, tuple[int, int]] = {}  # id(node) -> (values, depth), expanded

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        """Compose as PyYAML does, counting the values and depth an alias brings in."""
        mark = self.peek_event().start_mark
        if self.check_event(yaml.AliasEvent):
            node = super().compose_node(parent, index)
            if id(node) not in self._extent:
                raise _Refused(None, None, "expected an alias of a complete value, found one "
                               "inside the value it names (a recursive alias)", mark)
            self._count(*self._extent[id(node)], mark)
            return node
        tag = getattr(self.peek_event(), "tag", None)
        if tag not in (None, "!", "tag:yaml.org,2002:str"):
            shown = tag.replace("tag:yaml.org,2002:", "!!")
            raise _Refused(None, None, "expected untagged values (quote text rather than tag "
                           f"it), found the tag {shown!r}", mark)
        self._count(1, 1, mark)
        self._depth += 1
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        extents = [self._extent[id(child)] for child in _children(node)]
        self._extent[id(node)] = (
            1 + sum(n for n, _ in extents), 1 + max((d for _, d in extents), default=0)
        )
        return node

    def _count(self, nodes: int, depth: int, mark: yaml.Mark) -> None:
        self._nodes += nodes
        if self._nodes > MAX_YAML_NODES:
            raise _Refused(None, None, f"expected at most {MAX_YAML_NODES} values (each use of "
                           "an alias counting as the values it repeats), found more", mark)
        if self._depth + depth > MAX_YAML_DEPTH:
            raise _Refused(None, None, f"expected at most {MAX_YAML_DEPTH} levels of nested "
                           "lists and mappings, found more", mark)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        self.flatten_mapping(node)
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, str | int | float | bool):
                continue  # the base class rejects unhashable keys
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"found the key {key!r} twice", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """An integer, when a float can hold it (YAML integers have no size limit)."""
        try:
            value = super().construct_yaml_int(node)
        except ValueError:  # beyond Python's limit of digits for a conversion
            value = None
        if value is None or abs(value) > sys.float_info.max:
            digits = len(node.value.lstrip("+-"))
            raise _Refused(None, None, f"expected a number a float can hold (up to about 1.8e308), "
                           f"found an integer written with {digits} digits", node.start_mark)
        return value


_YamlLoader.add_constructor("tag:yaml.org,2002:int", _YamlLoader.construct_yaml_int)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [item for pair in node.value for item in pair]
    return node.value if isinstance(node, yaml.SequenceNode) else []


def _yaml_problem(exc: yaml.YAMLError, text: str) -> str:
    if isinstance(exc, yaml.reader.ReaderError):  # libyaml: a position in the UTF-8 bytes
        data = text.encode("utf-8")
        start = data.rfind(b"\n", 0, exc.position) + 1
        line = data.count(b"\n", 0, exc.position) + 1
        column = len(data[start : exc.position].decode("utf-8", "replace")) + 1
        return (
            f"expected YAML text, found the control character U+{exc.character:04X} at line "
            f"{line}, column {column}"
        )
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    if isinstance(exc, _Refused):
        return f"{exc.problem}{where}"
    problem = getattr(exc, "problem", None) or str(exc)
    return f"expected valid YAML, found a syntax error{where}: {problem}"


# --- documents and schemas ----------------------------------------------------------------------


@cache
def _schema(name: str) -> dict[str, Any]:
    return yaml.safe_load((SCHEMA_DIR / f"{name}.yaml").read_text(encoding="utf-8"))


@cache
def _validator(name: str) -> jsonschema.Draft202012Validator:
    schema = _schema(name)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _checked_document(raw: _Raw, path: Path, schema: str) -> dict[str, Any]:
    """The document in `path` (inside the raw folder), valid against `schema` with finite
    numbers, else DatasetError."""
    try:
        doc = read_yaml(_inside(raw, path))
    except InputError as exc:
        raise DatasetError([exc]) from None
    if doc is None:
        raise DatasetError([InputError(path, "expected a mapping of fields, found an empty file")])
    _raise_if(_schema_errors(doc, schema, path) or _non_finite_errors(doc, path))
    return doc


def _raise_if(errors: Sequence[InputError]) -> None:
    if errors:
        raise DatasetError(errors)


def _schema_errors(doc: Any, schema: str, path: Path) -> list[InputError]:
    """Every violation of `schema` by `doc`, sorted by field."""
    violations = sorted(
        _validator(schema).iter_errors(doc), key=lambda e: _path_key(e.absolute_path)
    )
    found = [
        InputError(path, problem, field=at or None)
        for violation in violations
        for at, problem in _explain(violation, _schema(schema))
    ]
    return _unique(found)


def _non_finite_errors(doc: Any, path: Path) -> list[InputError]:
    """NaN and infinite numbers, which YAML accepts (.nan, .inf) but no field does."""
    return [
        InputError(path, f"expected a finite number, found {value}", field=_json_path(at))
        for at, value in _numbers(doc, ())
        if not math.isfinite(value) and at[:1] != ("private",)
    ]


def _numbers(value: Any, at: tuple[Any, ...]) -> Iterator[tuple[tuple[Any, ...], float]]:
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _numbers(item, (*at, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _numbers(item, (*at, index))
    elif isinstance(value, float):
        yield at, value


def _unique(errors: Iterable[InputError]) -> list[InputError]:
    return list({str(error): error for error in errors}.values())


# --- schema violations as messages --------------------------------------------------------------

_TYPE_WORDS = {
    "string": "text",
    "number": "a number",
    "integer": "a whole number",
    "boolean": "true or false",
    "object": "a mapping",
    "array": "a list",
    "null": "null",
}
_BOUNDS = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}


def _explain(error: jsonschema.ValidationError, root: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(field, problem) pairs for one schema violation, in "expected ..., found ..." form."""
    at = list(error.absolute_path)
    kind, value, schema, instance = (
        error.validator,
        error.validator_value,
        error.schema,
        error.instance,
    )
    private = at[:1] == ["private"]
    described = schema.get("description") if isinstance(schema, Mapping) else None
    if kind == "required":
        props = schema.get("properties", {})
        return [
            (
                _json_path([*at, name]),
                f"required field is missing; expected {_expectation(props.get(name, {}), root)}",
            )
            for name in value
            if name not in instance
        ]
    if kind == "additionalProperties":
        allowed = sorted(schema.get("properties", {}))
        return [
            (_json_path([*at, key]), _unknown_field(str(key), allowed))
            for key in instance
            if key not in allowed
        ]
    found = _found(instance, private)
    if kind == "type":
        expected = _type_words(value) + (f" ({described})" if described else "")
        return [
            (_json_path(at), f"expected {expected}, found {found}{_quote_hint(value, instance)}")
        ]
    if kind in ("enum", "const"):
        options = value if kind == "enum" else [value]
        hint = _did_you_mean(str(instance), [str(o) for o in options])
        return [(_json_path(at), f"expected {_one_of(options)}, found {found}{hint}")]
    if kind == "pattern":
        expected = described or f"text matching the pattern {value}"
        return [(_json_path(at), f"expected {expected}, found {found}")]
    if kind in _BOUNDS:
        expected = "a number" + (f" ({described})" if described else "")
        return [(_json_path(at), f"expected {expected} {_BOUNDS[kind]} {value}, found {found}")]
    if kind in ("minItems", "maxItems", "minProperties", "minLength", "maxLength"):
        which = "at most" if kind.startswith("max") else "at least"
        unit = "character(s)" if kind.endswith("Length") else "item(s)"
        unit = "entries" if kind == "minProperties" else unit
        expected = f"{which} {value} {unit}" + (f" ({described})" if described else "")
        return [(_json_path(at), f"expected {expected}, found {found}")]
    if kind == "not":
        return [(_json_path(at), f"expected no such field here: {described or 'not allowed'}")]
    return [(_json_path(at), error.message)]


def _expectation(schema: Mapping[str, Any], root: Mapping[str, Any]) -> str:
    """What a (possibly $ref) subschema expects, in words."""
    ref = schema.get("$ref", "")
    if ref.startswith("#/$defs/"):
        schema = {**root["$defs"][ref.removeprefix("#/$defs/")], **schema}
    if "description" in schema:
        return schema["description"]
    if "enum" in schema:
        return _one_of(schema["enum"])
    return _type_words(schema.get("type", "a value"))


def _type_words(types: str | Sequence[str]) -> str:
    names = [types] if isinstance(types, str) else list(types)
    return " or ".join(_TYPE_WORDS.get(name, name) for name in names)


def _found(value: Any, private: bool = False) -> str:
    """A short description of a found value (private values are described, never shown)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, dict):
        return f"a mapping of {len(value)} field(s)"
    if isinstance(value, list):
        return f"a list of {len(value)} item(s)"
    if private:
        return "a value (not shown: private)"
    if isinstance(value, str):
        return f"text {_short(value)}"
    if isinstance(value, int | float):
        text = repr(value)
        return f"the number {text}" if len(text) <= 30 else f"a number of {len(text)} digits"
    return f"{type(value).__name__} {_short(repr(value))}"


def _short(text: str, limit: int = 60) -> str:
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


def _quote_hint(types: str | Sequence[str], value: Any) -> str:
    if "string" not in ([types] if isinstance(types, str) else types):
        return ""
    if isinstance(value, bool):
        return " (YAML reads unquoted yes/no/on/off/true/false as booleans; quote the value)"
    if isinstance(value, int | float):
        return " (YAML reads it as a number; quote the value to keep it as text)"
    return ""


def _unknown_field(key: str, allowed: Sequence[str]) -> str:
    hint = _did_you_mean(key, allowed)
    return f"unknown field{hint}" if hint else f"unknown field; expected one of {_list(allowed)}"


def _json_path(parts: Iterable[Any]) -> str:
    """A JSON path such as ``subjects[1].marker_set`` ('' for the whole document)."""
    text = ""
    for part in parts:
        if isinstance(part, int) and not isinstance(part, bool):
            text += f"[{part}]"
        elif isinstance(part, str) and part.isidentifier():
            text += f".{part}" if text else part
        else:
            text += f"[{json.dumps(str(part))}]"
    return text


def _path_key(parts: Iterable[Any]) -> tuple[tuple[int, int, str], ...]:
    return tuple((0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in parts)


# --- words for ids ------------------------------------------------------------------------------


def _did_you_mean(word: str, options: Iterable[str]) -> str:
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


def _unknown(what: str, value: str, known: Iterable[str], where: str = "") -> str:
    """Problem text for an id that is not among `known`, with a suggestion."""
    known = sorted(set(known))
    where = f" ({where})" if where else ""
    expected = f"expected a known {what}{where}, found {_short(value, 100)}"
    hint = _did_you_mean(value, known)
    if hint:
        return expected + hint
    return f"{expected}; known: {_list(known)}" if known else f"{expected}; none are defined"


def _one_of(options: Sequence[Any]) -> str:
    return "one of " + ", ".join(
        json.dumps(o) if not isinstance(o, str) else repr(o) for o in options
    )


def _list(items: Sequence[str], limit: int = 12) -> str:
    shown = ", ".join(repr(i) for i in items[:limit])
    return shown if len(items) <= limit else f"{shown}, ... ({len(items)} in all)"


@cache
def _slug() -> tuple[re.Pattern[str], str]:
    """The id pattern and its description, from the dataset schema (the one definition)."""
    slug = _schema("dataset")["$defs"]["slug"]
    return re.compile(slug["pattern"]), slug["description"]


def _is_id(value: str) -> bool:
    return _slug()[0].fullmatch(value) is not None


def _id_problem(name: str, what: str, siblings: Iterable[str]) -> str | None:
    """The problem of a file or folder name that is not an id, naming a sibling it differs
    from only in letter case (the two collide on case-insensitive file systems)."""
    if _is_id(name):
        return None
    folded = unicodedata.normalize("NFC", name).casefold()
    twin = next(
        (s for s in sorted(siblings)
         if s != name and unicodedata.normalize("NFC", s).casefold() == folded),
        None,
    )
    collision = f" (it differs from {twin!r} only in letter case)" if twin else ""
    return f"expected {what} to be {_slug()[1]}, found {_short(name, 100)}{collision}"


def _require_known(what: str, item_id: str, known: Sequence[str], folder: Path) -> None:
    if item_id not in known:
        raise DatasetError([InputError(folder, _unknown(what, item_id, known))])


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


# --- files named in documents -------------------------------------------------------------------


def _normal(relative: str) -> str:
    return PurePosixPath(relative).as_posix()


#: Unicode categories refused in paths: controls, invisible formatting (bidi overrides,
#: zero-width characters), surrogates, line and paragraph separators.
_UNSHOWN_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Zl", "Zp"})


def _path_problem(relative: str, folder: Path) -> str | None:
    """A relative path must be plain text that stays in its folder (the written form only)."""
    shown = _short(relative, 200)
    if any(unicodedata.category(c) in _UNSHOWN_CATEGORIES for c in relative):
        return f"expected a path without control or invisible characters, found {shown}"
    if "\\" in relative:
        return f"expected a relative path with '/' separators, found {shown}"
    if PurePosixPath(relative).is_absolute() or PureWindowsPath(relative).drive:
        return f"expected a path relative to {folder}, found the absolute path {shown}"
    if ".." in PurePosixPath(relative).parts:
        return f"expected a path inside {folder}, found {shown} (no '..')"
    return None


def _folded(relative: str) -> str:
    """A path as case-insensitive file systems compare it."""
    return unicodedata.normalize("NFC", _normal(relative)).casefold()


# --- dataset.yaml -------------------------------------------------------------------------------


def _info_errors(doc: Mapping[str, Any], path: Path) -> list[InputError]:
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
            _unknown("institution", p["institution"], institutions, "in institutions"),
            field=f"projects[{index}].institution",
        )
        for index, p in enumerate(doc["projects"])
        if p["institution"] not in institutions
    ]
    return errors


def _info_from(doc: Mapping[str, Any]) -> DatasetInfo:
    citation = doc["citation"]
    return DatasetInfo(
        name=doc["name"],
        version=doc["version"],
        license=doc["license"],
        citation=Citation(text=citation["text"], doi=citation.get("doi")),
        institutions=tuple(
            Institution(i["id"], i["name"], i["country"]) for i in doc["institutions"]
        ),
        projects=tuple(Project(p["id"], p["name"], p["institution"]) for p in doc["projects"]),
        description=doc.get("description"),
        homepage=doc.get("homepage"),
    )


# --- subjects -----------------------------------------------------------------------------------


def _subject_errors(doc: Mapping[str, Any], path: Path) -> list[InputError]:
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


def _subject_from(subject_id: str, doc: Mapping[str, Any]) -> Subject:
    measured = doc.get("anthropometrics", {})
    return Subject(
        id=subject_id,
        sex=doc["sex"],
        height_m=float(doc["height"]),
        mass_kg=float(doc["mass"]),
        age_years=_optional_float(doc.get("age")),
        anthropometrics=Anthropometrics(
            **{
                f"{name}_m": measured[name] / 1000
                for name in ANTHROPOMETRIC_NAMES
                if measured.get(name) is not None
            }
        ),
        private=MappingProxyType(dict(doc.get("private", {}))),
    )


def _optional_float(value: float | None) -> float | None:
    return None if value is None else float(value)


# --- objects ------------------------------------------------------------------------------------


def _object_errors(doc: Mapping[str, Any], path: Path) -> list[InputError]:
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


def _object_from(object_id: str, doc: Mapping[str, Any], mesh_source: Path) -> ObjectModel:
    return ObjectModel(
        id=object_id,
        label=doc["label"],
        kind=doc["kind"],
        markers=tuple(
            ObjectMarker(name, (float(x), float(y), float(z)))
            for name, (x, y, z) in sorted(doc["markers"].items())
        ),
        mesh=_normal(doc["mesh"]),
        mesh_source=mesh_source,
        mass_kg=_optional_float(doc.get("mass")),
        description=doc.get("description"),
    )


# --- motions ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Context:
    """What motions are checked against; subjects and objects map every id on disk."""

    info: DatasetInfo
    subjects: Mapping[str, _Entry]
    objects: Mapping[str, _Entry]
    resolve_tag: TagResolver | None
    marker_sets: Collection[str] | None

    def dependency_errors(self) -> Iterator[InputError]:
        """The problems of the subject and object files that were rejected."""
        for entry in (*self.subjects.values(), *self.objects.values()):
            if isinstance(entry, DatasetError):
                yield from entry.errors


def _motion(
    doc: Mapping[str, Any],
    path: Path,
    folder: Path,
    located: Mapping[str, Path | str],
    context: _Context,
) -> MotionSpec:
    """The motion in `doc` (the file `path`, real folder `folder`), whose named files are
    `located` (field → real path, or its problem); DatasetError listing every problem."""
    tags, tag_errors = _resolve_tags(doc.get("tags", []), path, context.resolve_tag)
    _raise_if(
        [
            *_subject_reference_errors(
                doc["subjects"], path, context.subjects, context.marker_sets
            ),
            *_object_reference_errors(doc.get("objects", []), path, context.objects),
            *_dataset_reference_errors(doc, path, context.info),
            *_date_errors(doc["date"], path),
            *tag_errors,
            *_motion_file_errors(doc, path, located),
        ]
    )
    sources = {at: real for at, real in located.items() if isinstance(real, Path)}
    return _motion_from(doc, path.parent.name, folder, tags, sources)


def _reference_errors(
    item_id: str, entries: Mapping[str, _Entry], path: Path, at: str, what: str, folder: str
) -> list[InputError]:
    """An id must name a file in `folder` that loaded without problems."""
    if item_id not in entries:
        where = f"a file {folder}/<id>.yaml"
        return [InputError(path, _unknown(what, item_id, entries, where), field=at)]
    entry = entries[item_id]
    if isinstance(entry, DatasetError):
        count = len(entry.errors)
        problem = f"expected a valid {what}, found {count} problem(s) in {entry.path}"
        return [InputError(path, problem, field=at)]
    return []


def _subject_reference_errors(
    listed: Sequence[Mapping[str, Any]],
    path: Path,
    subjects: Mapping[str, _Entry],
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
                _unknown("marker set", entry["marker_set"], marker_sets),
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
    listed: Sequence[Mapping[str, Any]], path: Path, objects: Mapping[str, _Entry]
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
        InputError(path, _unknown(what, value, known, f"in {DATASET_FILE}"), field=what)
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


def _resolve_tags(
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
    """Files: found (see `_locate_listed`), each listed once and not twice in different letter
    case, exactly one C3D, C3D files named .c3d."""
    named = _named_files(doc)
    errors = [
        InputError(path, problem, field=n.at)
        for n in named
        if isinstance(problem := located[n.at], str)
    ]
    errors += [
        InputError(path, f"expected a .c3d file, found {_short(n.path, 200)}", field=n.at)
        for n in named
        if n.kind == "c3d" and PurePosixPath(n.path).suffix.lower() != ".c3d"
    ]
    return errors + _same_file_errors(named, path, located) + _c3d_count_errors(doc["files"], path)


def _same_file_errors(
    named: Sequence[_Named], path: Path, located: Mapping[str, Path | str]
) -> list[InputError]:
    """One error for each file named again: the same file (also through a link), or a path
    that differs from another only in letter case."""
    first: dict[Path | str, _Named] = {}
    errors = []
    for entry in named:
        real = located[entry.at]
        again = first.get(real) if isinstance(real, Path) else None
        twin = first.get(_folded(entry.path))
        if again is not None:
            how = "again" if _normal(again.path) == _normal(entry.path) else "a link to it"
            problem = f"expected a unique file, found {_short(entry.path, 200)} {how} " \
                      f"(first at {again.at})"
        elif twin is not None and _normal(twin.path) != _normal(entry.path):
            problem = (
                f"expected a path that differs from {twin.at} ({_short(twin.path, 200)}) in more "
                f"than letter case, found {_short(entry.path, 200)} (the two collide on "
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


def _motion_from(
    doc: Mapping[str, Any],
    motion_id: str,
    folder: Path,
    tags: tuple[str, ...],
    sources: Mapping[str, Path],
) -> MotionSpec:
    return MotionSpec(
        id=motion_id,
        date=date.fromisoformat(doc["date"]),
        institution=doc["institution"],
        project=doc["project"],
        subjects=tuple(
            MotionSubject(
                id=s["id"],
                marker_set=s["marker_set"],
                prefix=s.get("prefix", ""),
                static_trial=MotionFile(
                    path=_normal(s["static_trial"]),
                    kind="c3d",
                    visibility="internal",
                    source=sources[f"subjects[{i}].static_trial"],
                )
                if "static_trial" in s
                else None,
            )
            for i, s in enumerate(doc["subjects"])
        ),
        objects=tuple(MotionObject(o["id"], o.get("prefix", "")) for o in doc.get("objects", [])),
        tags=tags,
        files=tuple(
            MotionFile(
                path=_normal(f["path"]),
                kind=f["kind"],
                visibility=f["visibility"],
                source=sources[f"files[{i}].path"],
                sync_offset_s=_optional_float(f.get("sync_offset_s")),
                camera=f.get("camera"),
            )
            for i, f in enumerate(doc["files"])
        ),
        folder=folder,
        comment=doc.get("comment"),
    )


# --- assembling ---------------------------------------------------------------------------------


def _valid(entries: Mapping[str, _Entry], kind: type[_T]) -> tuple[_T, ...]:
    return tuple(entry for _, entry in sorted(entries.items()) if isinstance(entry, kind))
