"""Descriptions of a batch of motions (:mod:`motiondb.raw.description`): tags and comment,
read from the motion.yaml files apart from the capture.

A batch's descriptions are one record, ``batches/describe/<batch>.json`` (internal: it holds
the comments before the privacy gate), which the tables rule joins with the stages' results.
Reading a description costs about a millisecond, so the job reads its whole batch again.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable, Sequence
from dataclasses import asdict
from functools import cache
from pathlib import Path

from motiondb import privacy
from motiondb.files import write_atomic
from motiondb.jobs.batches import stamp
from motiondb.layout import DERIVED_PREFIX, RAW_PREFIX, Layout
from motiondb.raw.description import Description, describe_motion
from motiondb.raw.folder import MOTION_FILE, MOTIONS_DIR, SUBJECTS_DIR
from motiondb.raw.loader import load_subject
from motiondb.raw.planning import PlannedInputs
from motiondb.stage import public_message
from motiondb.taxonomy import Tree

RECORD_FORMAT = 1
OUTPUT_FORMATS = {"descriptions": RECORD_FORMAT}  # its trigger's: another format is made again


def trigger(root: str | Path, motion_id: str, spec: PlannedInputs) -> list:
    """What the description of a motion reruns on (its entry in the batch's trigger file,
    motiondb.jobs.batches.update_trigger): size and modification time of its motion.yaml and
    of the subject files it names (their private values are checked for)."""
    root = Path(root)
    subjects = [p for p in spec.definitions if p.parent.name == SUBJECTS_DIR]
    return [[p.name, stamp(p)] for p in (root / MOTIONS_DIR / motion_id / MOTION_FILE,
                                         *subjects)]


def describe_batch(raw: Path, layout: Layout, motion_ids: Sequence[str], tree: Tree,
                   log: logging.Logger) -> list[Description]:
    """The descriptions of the batch's motions; errors name files as published (``raw/``). A
    motion whose description cannot be read for another reason (a bug) fails alone."""
    roots = ((raw, RAW_PREFIX), (layout.root, DERIVED_PREFIX))

    @cache
    def private_values(subject_id: str) -> tuple[privacy.PrivateValue, ...]:
        return tuple(privacy.private_values_of(subject_id, load_subject(raw, subject_id).private))

    found = []
    for motion_id in motion_ids:
        try:
            description = describe_motion(raw, motion_id, tree.resolve, private_values)
        except Exception as exc:  # a motion's failure, never the batch's
            log.error("motion %s: description failed", motion_id, exc_info=True)
            description = Description(motion_id, "failed", f"{type(exc).__name__}: {exc}")
        if description.error:
            description = Description(**{**asdict(description),
                                         "error": public_message(description.error, roots)})
        if description.status == "failed":
            log.error("motion %s: description FAILED: %s", motion_id, description.error)
        found.append(description)
    log.info("describe: %d motions, %d failed", len(found),
             sum(d.status == "failed" for d in found))
    return found


def write_descriptions(path: str | Path, batch: str, descriptions: Sequence[Description]) -> None:
    """Write a batch's descriptions atomically."""
    doc = {"format": RECORD_FORMAT, "batch": batch,
           "motions": [asdict(d) for d in sorted(descriptions, key=lambda d: d.motion_id)]}
    write_atomic(path, json.dumps(doc, indent=1, ensure_ascii=False) + "\n")


def read_descriptions(paths: Iterable[str | Path]) -> dict[str, Description]:
    """Several batches' descriptions merged: motion id -> its description."""
    found = {}
    for path in paths:
        for entry in json.loads(Path(path).read_text(encoding="utf-8"))["motions"]:
            found[entry["motion_id"]] = Description(**{**entry, "tags": tuple(entry["tags"])})
    return dict(sorted(found.items()))
