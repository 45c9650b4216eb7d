"""The marker sets a raw dataset's motions can name: MotionDB's own
(``config/model/markersets/``) and the dataset's (``markersets/<id>.yaml``, schema
``config/schemas/markerset.yaml``).

A dataset's marker set places each marker at an anatomical landmark of the model (a marker of
:data:`LANDMARK_SET`, optionally shifted) or on a segment at an offset, in the segment's frame as
fractions of body height. Its id must not be one of MotionDB's own sets. ``ik.calibrate`` fits
the offsets to each subject (:mod:`motiondb.body.calibration`).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from motiondb.body.model import BodyModel, Marker, MarkerSet, load_marker_sets, load_model
from motiondb.errors import InputError
from motiondb.raw.loader import load_marker_set_documents
from motiondb.raw.messages import DatasetError

LANDMARK_SET = "kit"
"""The marker set whose markers are the model's anatomical landmarks."""


def _unknown(what: str, name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return f"expected a {what}, found {name!r}{hint}"


def marker_set(set_id: str, doc: Mapping[str, Any], path: Path, model: BodyModel,
               landmarks: MarkerSet) -> MarkerSet:
    """The marker set of a validated ``markersets/<id>.yaml`` document; DatasetError listing
    every landmark or segment the model does not have."""
    segments = [s.name for s in model.segments]
    places = {m.name: m for m in landmarks.markers}
    markers, errors = [], []
    for label, spec in doc["markers"].items():
        if "landmark" in spec:
            base = places.get(spec["landmark"])
            if base is None:
                errors.append(InputError(path, _unknown(f"landmark of the model (a marker of "
                                                        f"the {landmarks.name} set)",
                                                        spec["landmark"], sorted(places)),
                                         field=f"markers.{label}.landmark"))
                continue
            offset = np.add(base.offset, spec.get("shift", (0.0, 0.0, 0.0)))
            markers.append(Marker(label, base.segment, tuple(float(v) for v in offset)))
        elif spec["segment"] not in segments:
            errors.append(InputError(path, _unknown("segment of the MMM model", spec["segment"],
                                                    segments), field=f"markers.{label}.segment"))
        else:
            markers.append(Marker(label, spec["segment"],
                                  tuple(float(v) for v in spec["offset"])))
    if errors:
        raise DatasetError(errors)
    return MarkerSet(set_id, doc.get("description", ""), tuple(markers))


def dataset_marker_sets(raw_root: str | Path) -> dict[str, MarkerSet | DatasetError]:
    """The raw dataset's own marker sets by id: each resolved on the model, or the DatasetError
    listing its file's problems."""
    own, model = load_marker_sets(), load_model()
    found: dict[str, MarkerSet | DatasetError] = {}
    for set_id, loaded in load_marker_set_documents(raw_root).items():
        if isinstance(loaded, DatasetError):
            found[set_id] = loaded
        elif set_id in own:
            found[set_id] = DatasetError([InputError(
                loaded[0], f"expected an id of its own, found {set_id!r}, one of MotionDB's "
                           "marker sets (rename the file)")])
        else:
            try:
                found[set_id] = marker_set(set_id, loaded[1], loaded[0], model, own[LANDMARK_SET])
            except DatasetError as exc:
                found[set_id] = exc
    return found


def problems(raw_root: str | Path) -> list[InputError]:
    """Every problem of the raw dataset's marker set files."""
    return [e for found in dataset_marker_sets(raw_root).values()
            if isinstance(found, DatasetError) for e in found.errors]


def known_ids(raw_root: str | Path | None) -> tuple[str, ...]:
    """The marker set ids motions may name: MotionDB's and the raw dataset's (valid or not)."""
    own = tuple(load_marker_sets())
    return own if raw_root is None else (*own, *load_marker_set_documents(raw_root))


def resolve(raw_root: str | Path | None, names: Iterable[str]) -> dict[str, MarkerSet]:
    """The marker sets ``names`` (MotionDB's or the raw dataset's); DatasetError listing the
    problems of the dataset's marker set files among them, KeyError for an unknown id."""
    own = load_marker_sets()
    wanted = set(names)
    theirs = dataset_marker_sets(raw_root) if raw_root is not None and wanted - set(own) else {}
    found, errors = {}, []
    for name in sorted(wanted):
        value = own.get(name) or theirs[name]
        if isinstance(value, DatasetError):
            errors += value.errors
        else:
            found[name] = value
    if errors:
        raise DatasetError(errors)
    return found
