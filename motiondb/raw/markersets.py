"""A raw dataset's own marker sets (``markersets/<id>.yaml``): which ids motions may name, the
labels ingestion matches, and every problem of their files.

Placing their markers on the model is :func:`motiondb.body.markersets.resolve` (reconstruction);
here the files are only read and checked against their schema, except in :func:`problems`,
which places them to report unknown landmarks and segments before a run.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from motiondb.body import markersets
from motiondb.body.model import load_marker_set_labels
from motiondb.errors import DatasetError, InputError
from motiondb.raw.loader import load_marker_set_documents

Document = tuple[Path, dict[str, Any]]


def dataset_documents(raw_root: str | Path) -> dict[str, Document | DatasetError]:
    """The dataset's marker set files by id: (file, validated document), or the DatasetError
    listing the file's problems (an id of MotionDB's own sets is one)."""
    own = load_marker_set_labels()
    found: dict[str, Document | DatasetError] = {}
    for set_id, loaded in load_marker_set_documents(raw_root).items():
        if not isinstance(loaded, DatasetError) and set_id in own:
            loaded = DatasetError([InputError(
                loaded[0], f"expected an id of its own, found {set_id!r}, one of MotionDB's "
                           "marker sets (rename the file)")])
        found[set_id] = loaded
    return found


def labels(
    documents: Mapping[str, Document | DatasetError],
) -> dict[str, tuple[str, ...] | DatasetError]:
    """Labels of every marker set a motion may name: MotionDB's and those of the dataset's
    ``documents`` (:func:`dataset_documents`), or the error of a set whose file has problems."""
    found: dict[str, tuple[str, ...] | DatasetError] = dict(load_marker_set_labels())
    for set_id, loaded in documents.items():
        found[set_id] = loaded if isinstance(loaded, DatasetError) else tuple(loaded[1]["markers"])
    return found


def problems(raw_root: str | Path) -> list[InputError]:
    """Every problem of the dataset's marker set files, including landmarks and segments the
    model does not have."""
    errors: list[InputError] = []
    for set_id, loaded in dataset_documents(raw_root).items():
        if isinstance(loaded, DatasetError):
            errors += loaded.errors
            continue
        try:
            markersets.resolve([set_id], {set_id: loaded})
        except DatasetError as exc:
            errors += exc.errors
    return errors


def known_ids(raw_root: str | Path | None) -> tuple[str, ...]:
    """The marker set ids motions may name: MotionDB's and the raw dataset's (valid or not)."""
    own = tuple(load_marker_set_labels())
    return own if raw_root is None else (*own, *load_marker_set_documents(raw_root))
