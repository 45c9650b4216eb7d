"""Marker sets on the model: MotionDB's own (``config/model/markersets/``) and a raw
dataset's own (``markersets/<id>.yaml``, schema ``config/schemas/markerset.yaml``; read by
:mod:`motiondb.raw.markersets`), placed on the model.

A dataset's marker set places each marker at an anatomical landmark of the model (a marker of
:data:`LANDMARK_SET`, optionally shifted) or on a segment at an offset, in the segment's frame as
fractions of body height. Its id must not be one of MotionDB's own sets. ``ik.calibrate`` fits
the offsets to each subject (:mod:`motiondb.recon.calibration`).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from motiondb.body.model import BodyModel, Marker, MarkerSet, load_marker_sets, load_model
from motiondb.errors import DatasetError, InputError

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
            markers.append(Marker(label, base.segment, tuple(float(v) for v in offset),
                                  float(spec.get("weight", base.weight))))
        elif spec["segment"] not in segments:
            errors.append(InputError(path, _unknown("segment of the MMM model", spec["segment"],
                                                    segments), field=f"markers.{label}.segment"))
        else:
            markers.append(Marker(label, spec["segment"],
                                  tuple(float(v) for v in spec["offset"]),
                                  float(spec.get("weight", 1.0))))
    if errors:
        raise DatasetError(errors)
    return MarkerSet(set_id, doc.get("description", ""), tuple(markers))


def resolve(names: Iterable[str],
            documents: Mapping[str, tuple[str | Path, Mapping[str, Any]]]) -> dict[str, MarkerSet]:
    """The marker sets ``names``: MotionDB's own, or a dataset's own from its validated
    ``documents`` (id → (file, document)) placed on the model; DatasetError listing the
    landmarks and segments the model does not have, KeyError for an unknown id."""
    own = load_marker_sets()
    found, errors = {}, []
    for name in sorted(set(names)):
        if name in own:
            found[name] = own[name]
            continue
        where, doc = documents[name]
        try:
            found[name] = marker_set(name, doc, Path(where), load_model(), own[LANDMARK_SET])
        except DatasetError as exc:
            errors += exc.errors
    if errors:
        raise DatasetError(errors)
    return found
