"""A motion's description: what its motion.yaml says the motion is (its tags in the motion
description tree, its comment), read apart from the capture.

No per-motion stage computes on the description, so it has its own small job (a batch's
motion.yaml files, the tree and the subjects' private values) and the dataset tables join it
with the stages' results: editing a motion's tags or comment redoes no ingestion, reconstruction,
analysis or video. Ingestion reads the rest of the file (:func:`motiondb.raw.loader.load_motion`
with ``capture=True``); :func:`capture_digest` is what the workflow compares to know when a
motion.yaml edit touches the capture.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motiondb import privacy
from motiondb.errors import InputError
from motiondb.raw.checks import TagResolver, resolve_tags
from motiondb.raw.documents import field_errors, is_id, read_yaml
from motiondb.raw.folder import DESCRIPTION_FIELDS, MOTION_FILE, MOTIONS_DIR, RawFolder, inside


@dataclass(frozen=True)
class Description:
    """A motion's description as read: ``status`` ok, failed (``error`` says why: the fields
    break the schema, a tag is not in the tree, the comment holds a subject's private value:
    then it is not kept) or skipped (the file cannot be read: ingestion reports that)."""

    motion_id: str
    status: str
    error: str | None = None
    tags: tuple[str, ...] = ()
    comment: str | None = None


def capture_digest(doc: Any, otherwise: str) -> str:
    """SHA-256 of what a motion.yaml says about the capture: its parsed document ``doc``
    without DESCRIPTION_FIELDS, or ``otherwise`` (e.g. its problem and file status) when it
    is not a mapping of fields."""
    if isinstance(doc, dict):
        kept = {k: v for k, v in doc.items() if k not in DESCRIPTION_FIELDS}
        otherwise = json.dumps(_canonical(kept))
    return hashlib.sha256(otherwise.encode("utf-8")).hexdigest()


def _canonical(value: Any) -> Any:
    """A YAML value as JSON with its mappings' keys sorted (keys of any type, as typed text)."""
    if isinstance(value, dict):
        return sorted([f"{type(k).__name__}:{k}", _canonical(v)] for k, v in value.items())
    if isinstance(value, list):
        return [_canonical(v) for v in value]
    return value if isinstance(value, (str, int, float, bool, type(None))) else repr(value)


def describe_motion(
    root: str | Path,
    motion_id: str,
    resolve_tag: TagResolver,
    private_values: Callable[[str], Sequence[privacy.PrivateValue]],
) -> Description:
    """Read and check the description of motion ``motion_id`` of the raw dataset at ``root``:
    tags resolved to node ids (sorted, unique), the comment checked for the private values of
    the subjects the motion names (``private_values(subject_id)``; a subject whose file cannot
    be read adds none: ingestion fails that motion). A failed description keeps what passed:
    the tags that resolve, the comment unless it leaks a private value."""
    raw = RawFolder(Path(root))
    path = raw.root / MOTIONS_DIR / motion_id / MOTION_FILE
    try:
        doc = read_yaml(inside(raw, path))
    except InputError:
        doc = None
    if not isinstance(doc, dict):
        return Description(motion_id, "skipped", "its motion.yaml cannot be read (see ingest)")
    problems = field_errors(doc, "motion", DESCRIPTION_FIELDS, path)
    if problems:
        return Description(motion_id, "failed", "; ".join(map(str, problems)))
    tags, problems = resolve_tags(doc.get("tags", []), path, resolve_tag)
    comment = doc.get("comment")
    values = [v for subject in _subject_ids(doc) for v in _values(private_values, subject)]
    leaks = privacy.Gate(values).check_text(f"motions/{motion_id}/{MOTION_FILE}: comment",
                                            comment or "")
    errors = [*map(str, problems), *(["privacy gate: " + "; ".join(map(str, leaks))]
                                     if leaks else [])]
    return Description(motion_id, "failed" if errors else "ok", "; ".join(errors) or None,
                       tags, None if leaks else comment)


def _subject_ids(doc: dict) -> list[str]:
    entries = doc.get("subjects") if isinstance(doc.get("subjects"), list) else []
    return [e["id"] for e in entries
            if isinstance(e, dict) and isinstance(e.get("id"), str) and is_id(e["id"])]


def _values(private_values: Callable[[str], Sequence[privacy.PrivateValue]],
            subject_id: str) -> Sequence[privacy.PrivateValue]:
    try:
        return private_values(subject_id)
    except InputError:
        return ()
