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

Loaded values are in SI units, named by suffix: ``_m`` metres (the anthropometric measurements,
written in millimetres, are converted), ``_kg`` kilograms, ``_s`` seconds; ages in years.

A problem in one file never hides the others: `load_dataset` keeps the valid motions and lists
every rejected file in `RawDataset.problems`; a motion that names a rejected subject or object is
rejected too. Only a root without a valid dataset.yaml, subjects/ or motions/ is fatal.
`public_dict()` of every record leaves out private subject details and local paths.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields
from datetime import date
from functools import cache
from pathlib import Path, PurePosixPath, PureWindowsPath
from types import MappingProxyType
from typing import Any, ClassVar, Literal, NamedTuple, TypeVar

import jsonschema
import numpy as np
import yaml

from motiondb.errors import InputError
from motiondb.paths import SCHEMA_DIR

DATASET_FILE = "dataset.yaml"
SUBJECTS_DIR = "subjects"
OBJECTS_DIR = "objects"
MOTIONS_DIR = "motions"
MOTION_FILE = "motion.yaml"

HEIGHT_RANGE_M = (0.5, 2.5)
MASS_RANGE_KG = (10.0, 300.0)
#: Shortest plausible manual measurement; anything shorter was most likely written in metres.
MIN_MEASUREMENT_MM = 10.0
#: Markers of an object must span a plane to this tolerance (metres) to define its pose.
MARKER_PLANE_TOLERANCE_M = 1e-3

Sex = Literal["female", "male", "other", "unknown"]
ObjectKind = Literal["manipulated", "environment"]
FileKind = Literal["c3d", "video", "force", "imu", "other"]
Visibility = Literal["public", "protected", "internal"]
TagResolver = Callable[[str], str]

_INTERNAL = MappingProxyType({"public": False})  # field metadata: left out of public_dict()
_T = TypeVar("_T")


class DatasetError(InputError):
    """A raw-dataset file is unusable; `errors` holds every problem found (at least one)."""

    def __init__(self, errors: Sequence[InputError]) -> None:
        self.errors = tuple(errors)
        first = self.errors[0]
        if len(self.errors) == 1:
            super().__init__(first.path, first.problem, field=first.field)
        else:
            listing = "\n".join(f"  {error}" for error in self.errors)
            super().__init__(first.path, f"{len(self.errors)} problems:\n{listing}")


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
    the convention of :mod:`motiondb.video`). Required for videos, optional for other non-C3D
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
    """A problem found in a file: the file and the full message (which starts with it)."""

    path: str
    message: str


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
    object_files = _files_under(root / OBJECTS_DIR)
    context = _Context(
        info=info,
        subjects=_load_all(root / SUBJECTS_DIR, _subject_file),
        objects=_load_all(root / OBJECTS_DIR, lambda path: _object_file(path, object_files)),
        resolve_tag=resolve_tag,
        marker_sets=marker_sets,
    )
    errors = list(context.dependency_errors())
    motions: list[MotionSpec] = []
    for motion_id in _motion_ids(root):
        folder = root / MOTIONS_DIR / motion_id
        try:
            doc = _read_motion(folder)
            motions.append(_motion(doc, folder, _files_under(folder), context))
        except DatasetError as exc:
            errors.extend(exc.errors)
    return RawDataset(
        root=root,
        info=info,
        subjects=_valid(context.subjects, Subject),
        objects=_valid(context.objects, ObjectModel),
        motions=tuple(motions),
        problems=tuple(
            sorted((Problem(str(e.path), str(e)) for e in errors), key=lambda p: p.path)
        ),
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
    _require_known("motion", motion_id, _motion_ids(root), root / MOTIONS_DIR)
    folder = root / MOTIONS_DIR / motion_id
    doc = _read_motion(folder)
    object_files = _files_under(root / OBJECTS_DIR)
    context = _Context(
        info=info,
        subjects=_load_some(root / SUBJECTS_DIR, [s["id"] for s in doc["subjects"]], _subject_file),
        objects=_load_some(
            root / OBJECTS_DIR,
            [o["id"] for o in doc.get("objects", [])],
            lambda path: _object_file(path, object_files),
        ),
        resolve_tag=resolve_tag,
        marker_sets=marker_sets,
    )
    try:
        return _motion(doc, folder, _files_under(folder), context)
    except DatasetError as exc:
        raise DatasetError([*exc.errors, *context.dependency_errors()]) from None


def load_dataset_info(root: str | Path) -> DatasetInfo:
    """Load and check dataset.yaml; raises DatasetError listing its problems."""
    return _load_info(Path(root))


def load_subject(root: str | Path, subject_id: str) -> Subject:
    """Load and check one subject file; raises DatasetError listing its problems."""
    folder = Path(root) / SUBJECTS_DIR
    _require_known("subject", subject_id, _definition_ids(folder), folder)
    return _subject_file(folder / f"{subject_id}.yaml")


def load_object(root: str | Path, object_id: str) -> ObjectModel:
    """Load and check one object file and its mesh; raises DatasetError listing its problems."""
    folder = Path(root) / OBJECTS_DIR
    _require_known("object", object_id, _definition_ids(folder), folder)
    return _object_file(folder / f"{object_id}.yaml", _files_under(folder))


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


# --- file system (the only I/O) -----------------------------------------------------------------


class _YamlLoader(yaml.SafeLoader):
    """Safe YAML that keeps dates as text (the schemas check them) and rejects duplicate keys."""

    yaml_implicit_resolvers: ClassVar[dict[str, list[tuple[str, re.Pattern[str]]]]] = {
        first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:timestamp"]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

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


def read_yaml(path: Path) -> Any:
    """The YAML document in `path`; InputError naming the line for unreadable files."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, "expected a file here, found none") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, f"expected a readable UTF-8 text file: {exc}") from None
    try:
        return yaml.load(text, Loader=_YamlLoader)
    except yaml.YAMLError as exc:
        raise InputError(path, _yaml_problem(exc)) from None


def _yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return f"expected valid YAML, found a syntax error{where}: {problem}"


def _files_under(folder: Path) -> frozenset[str]:
    """Relative POSIX paths of the files below `folder` (empty if it does not exist)."""
    return frozenset(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def _definition_ids(folder: Path) -> list[str]:
    """Ids of the <id>.yaml files directly in `folder`, sorted."""
    return sorted(p.stem for p in folder.glob("*.yaml") if p.is_file())


def _motion_ids(root: Path) -> list[str]:
    """Names of the motion folders, sorted (hidden folders are skipped)."""
    folder = root / MOTIONS_DIR
    return sorted(p.name for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))


def _require_folder(folder: Path, expected: str) -> None:
    if not folder.is_dir():
        raise DatasetError([InputError(folder, f"expected {expected}, found no folder")])


def _load_info(root: Path) -> DatasetInfo:
    """dataset.yaml, checked, after checking that `root` has the raw dataset layout."""
    _require_folder(root, "a raw dataset folder")
    path = root / DATASET_FILE
    doc = _checked_document(path, "dataset")
    _raise_if(_info_errors(doc, path))
    _require_folder(root / SUBJECTS_DIR, "a folder of subject files <id>.yaml")
    _require_folder(root / MOTIONS_DIR, "a folder of motion folders <id>/motion.yaml")
    return _info_from(doc)


def _subject_file(path: Path) -> Subject:
    doc = _checked_document(path, "subject")
    _raise_if([*_file_id_errors(path, "subject"), *_subject_errors(doc, path)])
    return _subject_from(path.stem, doc)


def _object_file(path: Path, object_files: frozenset[str]) -> ObjectModel:
    doc = _checked_document(path, "object")
    _raise_if([*_file_id_errors(path, "object"), *_object_errors(doc, path, object_files)])
    return _object_from(path.stem, doc, path.parent)


def _read_motion(folder: Path) -> dict[str, Any]:
    """<folder>/motion.yaml, checked against its schema (and the motion id, if that is bad)."""
    path = folder / MOTION_FILE
    try:
        return _checked_document(path, "motion")
    except DatasetError as exc:
        raise DatasetError([*_motion_id_errors(folder.name, path), *exc.errors]) from None


_Entry = Any  # a loaded record, the DatasetError that rejected its file, or None (not loaded)


def _load_all(folder: Path, load: Callable[[Path], Any]) -> dict[str, _Entry]:
    """Every <id>.yaml in `folder`, loaded or rejected."""
    return _load_some(folder, _definition_ids(folder), load)


def _load_some(folder: Path, ids: Iterable[str], load: Callable[[Path], Any]) -> dict[str, _Entry]:
    """Every id on disk in `folder`: those in `ids` loaded or rejected, the others None."""
    entries: dict[str, _Entry] = dict.fromkeys(_definition_ids(folder))
    for item_id in sorted(set(ids) & set(entries)):
        try:
            entries[item_id] = load(folder / f"{item_id}.yaml")
        except DatasetError as exc:
            entries[item_id] = exc
    return entries


# --- documents and schemas ----------------------------------------------------------------------


@cache
def _schema(name: str) -> dict[str, Any]:
    return yaml.safe_load((SCHEMA_DIR / f"{name}.yaml").read_text(encoding="utf-8"))


@cache
def _validator(name: str) -> jsonschema.Draft202012Validator:
    schema = _schema(name)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _checked_document(path: Path, schema: str) -> dict[str, Any]:
    """The document in `path`, valid against `schema` with finite numbers, else DatasetError."""
    try:
        doc = read_yaml(path)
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
    if kind in ("minItems", "maxItems", "minProperties", "minLength"):
        which = "at most" if kind == "maxItems" else "at least"
        unit = {"minLength": "character(s)", "minProperties": "entries"}.get(kind, "item(s)")
        expected = f"{which} {value} {unit}" + (f" ({described})" if described else "")
        return [(_json_path(at), f"expected {expected}, found {found}")]
    if kind == "uniqueItems":
        twice = sorted({json.dumps(i) for i in instance if instance.count(i) > 1})
        return [(_json_path(at), f"expected no repeated items, found {', '.join(twice)} repeated")]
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
        return f"the number {value!r}"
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

    A case-insensitive equal if there is one, else abbreviations ('f': 'female') and spellings.
    """
    choices = sorted(set(options) - {word})
    folded = word.casefold()
    close = [o for o in choices if o.casefold() == folded]
    if not close:
        close = [o for o in choices if folded and o.casefold().startswith(folded)]
        close += difflib.get_close_matches(word, choices, n=3, cutoff=0.6)
        close = list(dict.fromkeys(close))[:3]
    return f"; did you mean {' or '.join(repr(o) for o in close)}?" if close else ""


def _unknown(what: str, value: str, known: Iterable[str], where: str = "") -> str:
    """Problem text for an id that is not among `known`, with a suggestion."""
    known = sorted(set(known))
    expected = f"expected a known {what}{f' ({where})' if where else ''}, found {value!r}"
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


def _slug_problem(value: str, what: str) -> str | None:
    pattern, description = _slug()
    return (
        None if pattern.search(value) else f"expected {what} to be {description}, found {value!r}"
    )


def _file_id_errors(path: Path, what: str) -> list[InputError]:
    problem = _slug_problem(path.stem, f"the file name (the {what} id)")
    return [InputError(path, problem)] if problem else []


def _motion_id_errors(motion_id: str, path: Path) -> list[InputError]:
    problem = _slug_problem(motion_id, "the folder name (the motion id)")
    return [InputError(path, problem)] if problem else []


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


def _file_errors(relative: str, path: Path, at: str, existing: frozenset[str]) -> list[InputError]:
    """A relative path must stay in its folder (path.parent) and name an existing file."""
    if "\\" in relative:
        problem = f"expected a relative path with '/' separators, found {relative!r}"
    elif PurePosixPath(relative).is_absolute() or PureWindowsPath(relative).drive:
        problem = f"expected a path relative to {path.parent}, found the absolute path {relative!r}"
    elif ".." in PurePosixPath(relative).parts:
        problem = f"expected a path inside {path.parent}, found {relative!r} (no '..')"
    elif _normal(relative) not in existing:
        problem = (
            f"expected an existing file (relative to {path.parent}), found no file "
            f"{relative!r}{_did_you_mean(_normal(relative), existing)}"
        )
    else:
        return []
    return [InputError(path, problem, field=at)]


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


def _object_errors(
    doc: Mapping[str, Any], path: Path, object_files: frozenset[str]
) -> list[InputError]:
    errors = _file_errors(doc["mesh"], path, "mesh", object_files)
    if not _spans_plane(list(doc["markers"].values())):
        problem = (
            f"expected markers that span a plane (not all on one line, within "
            f"{MARKER_PLANE_TOLERANCE_M * 1000:g} mm), so that they define a pose; found "
            f"them on a line"
        )
        errors.append(InputError(path, problem, field="markers"))
    return errors


def _spans_plane(positions: Sequence[Sequence[float]]) -> bool:
    centred = np.asarray(positions, dtype=float) - np.mean(positions, axis=0)
    return int(np.linalg.matrix_rank(centred, tol=MARKER_PLANE_TOLERANCE_M)) >= 2


def _object_from(object_id: str, doc: Mapping[str, Any], folder: Path) -> ObjectModel:
    mesh = _normal(doc["mesh"])
    return ObjectModel(
        id=object_id,
        label=doc["label"],
        kind=doc["kind"],
        markers=tuple(
            ObjectMarker(name, (float(x), float(y), float(z)))
            for name, (x, y, z) in sorted(doc["markers"].items())
        ),
        mesh=mesh,
        mesh_source=folder / mesh,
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
    doc: Mapping[str, Any], folder: Path, existing: frozenset[str], context: _Context
) -> MotionSpec:
    """The motion in `doc` (files `existing` in `folder`); DatasetError listing every problem."""
    path = folder / MOTION_FILE
    tags, tag_errors = _resolve_tags(doc.get("tags", []), path, context.resolve_tag)
    _raise_if(
        [
            *_motion_id_errors(folder.name, path),
            *_subject_reference_errors(
                doc["subjects"], path, context.subjects, context.marker_sets
            ),
            *_object_reference_errors(doc.get("objects", []), path, context.objects),
            *_dataset_reference_errors(doc, path, context.info),
            *_date_errors(doc["date"], path),
            *tag_errors,
            *_motion_file_errors(doc, path, existing),
        ]
    )
    return _motion_from(doc, folder, tags)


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
    """The tags' node ids (sorted, unique), and an error for each term the resolver rejects."""
    if resolve_tag is None:
        return tuple(sorted(set(terms))), []
    nodes: set[str] = set()
    errors = []
    for index, term in enumerate(terms):
        try:
            nodes.add(resolve_tag(term))
        except InputError as exc:
            errors.append(InputError(path, exc.problem, field=f"tags[{index}]"))
    return tuple(sorted(nodes)), errors


def _motion_file_errors(
    doc: Mapping[str, Any], path: Path, existing: frozenset[str]
) -> list[InputError]:
    """Files: inside the folder and present, listed once, exactly one C3D, C3D files named .c3d."""
    named = [(f"files[{i}].path", f["path"], f["kind"]) for i, f in enumerate(doc["files"])]
    named += [
        (f"subjects[{i}].static_trial", s["static_trial"], "c3d")
        for i, s in enumerate(doc["subjects"])
        if "static_trial" in s
    ]
    errors = [e for at, relative, _ in named for e in _file_errors(relative, path, at, existing)]
    errors += [
        InputError(path, f"expected a .c3d file, found {relative!r}", field=at)
        for at, relative, kind in named
        if kind == "c3d" and PurePosixPath(relative).suffix.lower() != ".c3d"
    ]
    fields_of = [at for at, _, _ in named]
    errors += _duplicate_errors(
        [_normal(r) for _, r, _ in named], path, fields_of.__getitem__, "file"
    )
    return errors + _c3d_count_errors(doc["files"], path)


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


def _motion_from(doc: Mapping[str, Any], folder: Path, tags: tuple[str, ...]) -> MotionSpec:
    return MotionSpec(
        id=folder.name,
        date=date.fromisoformat(doc["date"]),
        institution=doc["institution"],
        project=doc["project"],
        subjects=tuple(
            MotionSubject(
                id=s["id"],
                marker_set=s["marker_set"],
                prefix=s.get("prefix", ""),
                static_trial=_static_trial(s["static_trial"], folder)
                if "static_trial" in s
                else None,
            )
            for s in doc["subjects"]
        ),
        objects=tuple(MotionObject(o["id"], o.get("prefix", "")) for o in doc.get("objects", [])),
        tags=tags,
        files=tuple(_motion_file(f, folder) for f in doc["files"]),
        folder=folder,
        comment=doc.get("comment"),
    )


def _motion_file(entry: Mapping[str, Any], folder: Path) -> MotionFile:
    relative = _normal(entry["path"])
    return MotionFile(
        path=relative,
        kind=entry["kind"],
        visibility=entry["visibility"],
        source=folder / relative,
        sync_offset_s=_optional_float(entry.get("sync_offset_s")),
        camera=entry.get("camera"),
    )


def _static_trial(relative: str, folder: Path) -> MotionFile:
    path = _normal(relative)
    return MotionFile(path=path, kind="c3d", visibility="internal", source=folder / path)


# --- assembling ---------------------------------------------------------------------------------


def _valid(entries: Mapping[str, _Entry], kind: type[_T]) -> tuple[_T, ...]:
    return tuple(entry for _, entry in sorted(entries.items()) if isinstance(entry, kind))
