"""The records of a loaded raw dataset: frozen dataclasses, sorted by id.

Loaded values are in SI units, named by suffix: ``_m`` metres (the anthropometric measurements,
written in millimetres, are converted), ``_kg`` kilograms, ``_s`` seconds; ages in years.
`public_dict()` of every record leaves out private subject details and local paths.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from datetime import date
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, TypeVar

from motiondb.raw.messages import Problem

Sex = Literal["female", "male", "other", "unknown"]
ObjectKind = Literal["manipulated", "environment"]
FileKind = Literal["c3d", "video", "force", "imu", "other"]
Visibility = Literal["public", "protected", "internal"]

#: Visibilities from the least to the most visible.
VISIBILITY_ORDER: tuple[Visibility, ...] = ("internal", "protected", "public")

_INTERNAL = MappingProxyType({"public": False})  # field metadata: left out of public_dict()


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
    session: str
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
