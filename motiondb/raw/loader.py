"""The loader of a raw dataset: its records, checked, with every problem found.

Each YAML file of the folder (:mod:`motiondb.raw.folder`) is checked against its JSON Schema
(:mod:`motiondb.raw.documents`), then against the rest of the dataset (references, files on
disk, plausibility: :mod:`motiondb.raw.checks`); problems are worded by
:mod:`motiondb.raw.messages`, and the records are those of :mod:`motiondb.raw.records`.

A problem in one file never hides the others: `load_dataset` keeps the valid motions and lists
every rejected file, and every folder that cannot be a motion, in `RawDataset.problems`; a motion
that names a rejected subject or object is rejected too. Only a root without a valid
dataset.yaml, subjects/ or motions/ is fatal.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Mapping
from datetime import date
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

from motiondb.errors import DatasetError, InputError
from motiondb.raw.checks import (
    Context,
    Entry,
    TagResolver,
    info_errors,
    motion_problems,
    object_errors,
    subject_errors,
)
from motiondb.raw.folder import (
    DATASET_FILE,
    MARKERSETS_DIR,
    MOTION_FILE,
    MOTIONS_DIR,
    OBJECTS_DIR,
    SUBJECTS_DIR,
    RawFolder,
    checked_document,
    definition_path,
    definitions_in,
    layout_errors,
    locate_listed,
    locate_mesh,
    normal_path,
    read_motion,
    require_motion,
)
from motiondb.raw.messages import Problem, raise_if
from motiondb.raw.records import (
    ANTHROPOMETRIC_NAMES,
    Anthropometrics,
    Citation,
    DatasetInfo,
    Institution,
    MotionFile,
    MotionObject,
    MotionSpec,
    MotionSubject,
    ObjectMarker,
    ObjectModel,
    Project,
    RawDataset,
    Subject,
)

_T = TypeVar("_T")


def load_dataset(
    root: str | Path,
    *,
    resolve_tag: TagResolver | None = None,
    marker_sets: Collection[str] | None = None,
    motions: bool = True,
) -> RawDataset:
    """Load and check the whole raw dataset at `root` (without its motions when `motions` is
    false: the dataset, subject and object files and the names in the folder only).

    `resolve_tag` maps a tag term to its node id, raising InputError for unknown terms (None:
    tags are not checked); `marker_sets` are the known marker set names (None: not checked).
    Raises DatasetError only when the dataset as a whole is unusable.
    """
    root = Path(root)
    info = _load_info(root)
    raw = RawFolder(root)
    context = Context(
        info=info,
        subjects=_load_all(raw, SUBJECTS_DIR, _subject_file),
        objects=_load_all(raw, OBJECTS_DIR, _object_file),
        resolve_tag=resolve_tag,
        marker_sets=marker_sets,
    )
    errors = [*layout_errors(raw), *context.dependency_errors()]
    loaded: list[MotionSpec] = []
    for motion_id in raw.motions.folders if motions else ():
        try:
            loaded.append(_checked_motion(raw, motion_id, read_motion(raw, motion_id), context))
        except DatasetError as exc:
            errors.extend(exc.errors)
    return RawDataset(
        root=root,
        info=info,
        subjects=_valid(context.subjects, Subject),
        objects=_valid(context.objects, ObjectModel),
        motions=tuple(loaded),
        problems=tuple(sorted((Problem.of(e) for e in errors), key=lambda p: p.path)),
    )


def load_motion(
    root: str | Path,
    motion_id: str,
    *,
    resolve_tag: TagResolver | None = None,
    marker_sets: Collection[str] | None = None,
    capture: bool = False,
    folder: RawFolder | None = None,
) -> MotionSpec:
    """Load and check one motion, reading only the subjects and objects it names (`capture`:
    not its description, whose fields are then neither checked nor loaded: no tags, no
    comment; motiondb.raw.description reads them). `folder`: the dataset's folder as already
    listed, for loading many motions (listing it costs in proportion to the motions).

    Raises DatasetError listing every problem of the motion and of the files it depends on.
    """
    root = Path(root)
    info = _load_info(root)
    raw = folder or RawFolder(root)
    require_motion(raw, motion_id)
    doc = read_motion(raw, motion_id, capture)
    context = Context(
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
    raw = RawFolder(Path(root))
    found: dict[str, tuple[Path, dict[str, Any]] | DatasetError] = {}
    for set_id in definitions_in(raw, MARKERSETS_DIR)[0]:
        path = raw.root / MARKERSETS_DIR / f"{set_id}.yaml"
        try:
            found[set_id] = (path, checked_document(raw, path, "markerset"))
        except DatasetError as exc:
            found[set_id] = exc
    return found


def load_dataset_info(root: str | Path) -> DatasetInfo:
    """Load and check dataset.yaml; raises DatasetError listing its problems."""
    return _load_info(Path(root))


def load_subject(root: str | Path, subject_id: str) -> Subject:
    """Load and check one subject file; raises DatasetError listing its problems."""
    raw = RawFolder(Path(root))
    return _subject_file(raw, definition_path(raw, SUBJECTS_DIR, subject_id))


def load_object(root: str | Path, object_id: str) -> ObjectModel:
    """Load and check one object file and its mesh; raises DatasetError listing its problems."""
    raw = RawFolder(Path(root))
    return _object_file(raw, definition_path(raw, OBJECTS_DIR, object_id))


def validate_dataset(
    root: str | Path,
    *,
    resolve_tag: TagResolver | None = None,
    marker_sets: Collection[str] | None = None,
    motions: bool = True,
) -> list[str]:
    """Every problem of the raw dataset at `root` as a message, sorted by file; [] if valid
    (of its motions too unless `motions` is false)."""
    try:
        dataset = load_dataset(root, resolve_tag=resolve_tag, marker_sets=marker_sets,
                               motions=motions)
    except DatasetError as exc:
        return [str(error) for error in exc.errors]
    return [problem.message for problem in dataset.problems]


# --- loading ------------------------------------------------------------------------------------


def _require_folder(folder: Path, expected: str) -> None:
    if not folder.is_dir():
        raise DatasetError([InputError(folder, f"expected {expected}, found no folder")])


def _load_info(root: Path) -> DatasetInfo:
    """dataset.yaml, checked, after checking that `root` has the raw dataset layout."""
    _require_folder(root, "a raw dataset folder")
    path = root / DATASET_FILE
    doc = checked_document(RawFolder(root), path, "dataset")
    raise_if(info_errors(doc, path))
    _require_folder(root / SUBJECTS_DIR, "a folder of subject files <id>.yaml")
    _require_folder(root / MOTIONS_DIR, "a folder of motion folders <id>/motion.yaml")
    return _info_from(doc)


def _subject_file(raw: RawFolder, path: Path) -> Subject:
    doc = checked_document(raw, path, "subject")
    raise_if(subject_errors(doc, path))
    return _subject_from(path.stem, doc)


def _object_file(raw: RawFolder, path: Path) -> ObjectModel:
    doc = checked_document(raw, path, "object")
    mesh = locate_mesh(raw, doc["mesh"])
    errors = object_errors(doc, path)
    if isinstance(mesh, str):
        raise DatasetError([InputError(path, mesh, field="mesh"), *errors])
    raise_if(errors)
    return _object_from(path.stem, doc, mesh)


def _checked_motion(
    raw: RawFolder, motion_id: str, doc: Mapping[str, Any], context: Context
) -> MotionSpec:
    """The motion `doc` describes, checked against the files on disk and `context`."""
    path = raw.root / MOTIONS_DIR / motion_id / MOTION_FILE
    located = locate_listed(raw, motion_id, doc)
    return _motion(doc, path, raw.motions.folders[motion_id], located, context)


def _motion(
    doc: Mapping[str, Any],
    path: Path,
    folder: Path,
    located: Mapping[str, Path | str],
    context: Context,
) -> MotionSpec:
    """The motion in `doc` (the file `path`, real folder `folder`), whose named files are
    `located` (field → real path, or its problem); DatasetError listing every problem."""
    tags, problems = motion_problems(doc, path, located, context)
    raise_if(problems)
    sources = {at: real for at, real in located.items() if isinstance(real, Path)}
    return _motion_from(doc, path.parent.name, folder, tags, sources)


def _load_all(
    raw: RawFolder, folder: str, load: Callable[[RawFolder, Path], Any]
) -> dict[str, Entry]:
    """Every definition in `folder`, loaded or rejected."""
    return _load_some(raw, folder, definitions_in(raw, folder)[0], load)


def _load_some(
    raw: RawFolder, folder: str, ids: Iterable[str], load: Callable[[RawFolder, Path], Any]
) -> dict[str, Entry]:
    """Every definition in `folder`: those in `ids` loaded or rejected, the others None."""
    entries: dict[str, Entry] = dict.fromkeys(definitions_in(raw, folder)[0])
    for item_id in sorted(set(ids) & set(entries)):
        try:
            entries[item_id] = load(raw, raw.root / folder / f"{item_id}.yaml")
        except DatasetError as exc:
            entries[item_id] = exc
    return entries


# --- records from documents ---------------------------------------------------------------------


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


def _object_from(object_id: str, doc: Mapping[str, Any], mesh_source: Path) -> ObjectModel:
    return ObjectModel(
        id=object_id,
        label=doc["label"],
        kind=doc["kind"],
        markers=tuple(
            ObjectMarker(name, (float(x), float(y), float(z)))
            for name, (x, y, z) in sorted(doc["markers"].items())
        ),
        mesh=normal_path(doc["mesh"]),
        mesh_source=mesh_source,
        mass_kg=_optional_float(doc.get("mass")),
        description=doc.get("description"),
    )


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
        session=doc.get("session", doc["date"]),
        institution=doc["institution"],
        project=doc["project"],
        subjects=tuple(
            MotionSubject(
                id=s["id"],
                marker_set=s["marker_set"],
                prefix=s.get("prefix", ""),
                static_trial=MotionFile(
                    path=normal_path(s["static_trial"]),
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
                path=normal_path(f["path"]),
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


def _valid(entries: Mapping[str, Entry], kind: type[_T]) -> tuple[_T, ...]:
    return tuple(entry for _, entry in sorted(entries.items()) if isinstance(entry, kind))
