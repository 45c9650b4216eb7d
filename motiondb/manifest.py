"""The per-motion manifest: what ingestion found out about one motion, for every later stage.

Ingestion (:mod:`motiondb.raw.ingest`) is the one per-motion stage that reads the raw dataset;
it writes ``motions/<id>/manifest.json`` (:mod:`motiondb.layout`), and every later stage is a
function of the manifest, the motion's per-motion inputs and its options. The manifest is
internal (it holds local paths and is never published); it is also ingestion's stage status
(``motion_id``, ``status``, ``error``, read by :func:`motiondb.stage.read_status`).

Units: seconds, hertz, metres, kilograms; object marker positions and mesh bounds in the
object's frame. ``format`` is bumped whenever a field changes meaning.
"""

from __future__ import annotations

import hashlib
import json
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from functools import cache
from pathlib import Path
from typing import Any

from motiondb.errors import InputError
from motiondb.files import write_atomic
from motiondb.layout import raw_motion_file

MANIFEST_FORMAT = 4

Vector = tuple[float, float, float]


@dataclass(frozen=True)
class FileEntry:
    """A raw file of the motion: ``path`` as its motion.yaml lists it, ``source`` where it is
    (links resolved; local, never published), size and SHA-256 (read once, by ingestion; for
    public files only), and the sync offset (``t_file = t_c3d + sync_offset_s``)."""

    path: str
    kind: str
    visibility: str
    source: str
    bytes: int | None = None
    sha256: str | None = None
    sync_offset_s: float | None = None
    camera: str | None = None
    blur_overrides: str | None = None  # a video's manual blur override file, where it is

    def public_path(self, motion_id: str) -> str:
        """The file's public name (``raw/motions/<id>/<path>``)."""
        return raw_motion_file(motion_id, self.path)


@dataclass(frozen=True)
class SubjectEntry:
    """A subject of the motion: size, marker set (MotionDB's own, or the dataset's own set with
    its validated document and public file name, placed on the model by reconstruction), label
    prefix, static trial, and what ingestion matched in the capture."""

    id: str
    height_m: float
    mass_kg: float
    marker_set: str
    prefix: str = ""
    static_trial: FileEntry | None = None
    marker_set_file: str | None = None
    marker_set_document: Mapping[str, Any] | None = None
    detected_marker_set: str | None = None
    n_markers: int | None = None


@dataclass(frozen=True)
class ObjectMarker:
    """A marker of an object model at ``position_m`` in the object's frame."""

    name: str
    position_m: Vector


@dataclass(frozen=True)
class ObjectEntry:
    """An object of the motion: its marker layout, label prefix, kind, and for environment
    elements the bounds (low, high corner) of each connected part of its mesh (object frame,
    m; motiondb.formats.obj.part_bounds): its support surfaces."""

    id: str
    kind: str
    markers: tuple[ObjectMarker, ...]
    prefix: str = ""
    mesh_parts_m: tuple[tuple[Vector, Vector], ...] = ()
    n_markers: int | None = None


@dataclass(frozen=True)
class VideoEntry:
    """A video of the motion as probed by ingestion, with its sync check."""

    path: str
    camera: str | None
    codec: str
    width: int
    height: int
    fps: float
    n_frames: int
    duration_s: float
    sync_offset_s: float | None
    sync_ok: bool


@dataclass(frozen=True)
class Manifest:
    """One motion as ingested: status, metadata, subjects, objects, files and capture facts.

    A motion whose ingestion failed has ``status == "failed"`` and what was known before the
    failure (nothing but its id when its motion.yaml could not be read)."""

    motion_id: str
    status: str
    error: str | None = None
    warnings: tuple[str, ...] = ()
    raw_root: str | None = None  # local folder of the raw dataset (for public messages)
    date: str | None = None
    session: str | None = None  # the capture session (motion.yaml; default the date)
    institution: str | None = None
    project: str | None = None
    subjects: tuple[SubjectEntry, ...] = ()
    objects: tuple[ObjectEntry, ...] = ()
    files: tuple[FileEntry, ...] = ()
    rate_hz: float | None = None
    n_frames: int | None = None
    duration_s: float | None = None
    videos: tuple[VideoEntry, ...] = ()
    analog_units: tuple[str, ...] = ()
    rows: Mapping[str, int] = field(default_factory=dict)
    withheld: tuple[Mapping[str, str], ...] = ()  # {path, sha256} never to be published
    format: int = MANIFEST_FORMAT

    @property
    def ok(self) -> bool:
        """Whether ingestion succeeded."""
        return self.status == "ok"

    @property
    def c3d(self) -> FileEntry | None:
        """The motion's C3D file (None when unknown)."""
        return next((f for f in self.files if f.kind == "c3d"), None)

    @property
    def data_visibility(self) -> str | None:
        """Visibility of the C3D file, which every datum derived from it inherits."""
        return self.c3d.visibility if self.c3d else None

    def to_json(self) -> str:
        """The manifest file's text (keys in field order, deterministic)."""
        return json.dumps(asdict(self), indent=1, ensure_ascii=False) + "\n"

    def capture_digest(self) -> str:
        """SHA-256 of what the manifest says about the capture (files and their checksums,
        subjects, objects, frames), not of where and when it was made (:data:`DESCRIPTIVE`):
        what the stages after ingestion depend on, so that correcting a motion's project
        redoes no reconstruction. (Its tags and comment are not in the manifest at all:
        motiondb.raw.description.)"""
        doc = {k: v for k, v in asdict(self).items() if k not in DESCRIPTIVE}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode("utf-8")).hexdigest()

    @classmethod
    def from_json(cls, text: str, where: str | Path = "manifest.json") -> Manifest:
        """A manifest from its text; InputError naming ``where`` for another format."""
        return _converter(cls)(_document(text, where))


def _document(text: str, where: str | Path) -> dict:
    """A manifest's parsed JSON; InputError naming ``where`` for another format."""
    doc = json.loads(text)
    if doc.get("format") != MANIFEST_FORMAT:
        raise InputError(where, f"expected a manifest of format {MANIFEST_FORMAT}, found "
                                f"{doc.get('format')!r}: rerun ingestion")
    return doc


DESCRIPTIVE = ("date", "institution", "project", "warnings", "raw_root")
"""Manifest fields that say where and when a motion was made (and where its raw folder is on
this machine); no stage after ingestion computes on them."""


def read_manifest(path: str | Path) -> Manifest:
    """Read a manifest file."""
    return Manifest.from_json(Path(path).read_text(encoding="utf-8"), path)


def read_manifest_files(path: str | Path) -> tuple[FileEntry, ...]:
    """A manifest file's raw files (its ``files``) without the rest of the manifest."""
    doc = _document(Path(path).read_text(encoding="utf-8"), path)
    return _converter(tuple[FileEntry, ...])(doc.get("files", ()))


def write_manifest(path: str | Path, manifest: Manifest) -> None:
    """Write a manifest file atomically."""
    write_atomic(path, manifest.to_json())


def _same(value: Any) -> Any:
    return value


@cache
def _converter(kind: Any) -> Callable[[Any], Any]:
    """The function making parsed JSON an instance of the type ``kind`` (made once per type:
    resolving type hints is slow)."""
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        inner = _converter(next(a for a in typing.get_args(kind) if a is not type(None)))
        return lambda value: None if value is None else inner(value)
    if isinstance(kind, type) and hasattr(kind, "__dataclass_fields__"):
        hints = typing.get_type_hints(kind)
        members = tuple((f.name, _converter(hints[f.name])) for f in fields(kind))
        return lambda value: kind(**{name: convert(value[name]) for name, convert in members
                                     if name in value})
    if origin is tuple:
        args = typing.get_args(kind)
        if len(args) == 2 and args[1] is Ellipsis:
            item = _converter(args[0])
            return lambda value: tuple(item(v) for v in value)
        items = tuple(_converter(a) for a in args)
        return lambda value: tuple(c(v) for c, v in zip(items, value, strict=True))
    return _same
