"""A motion's description (tags, comment) read apart from its capture."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from motiondb import privacy
from motiondb.body.model import load_marker_sets
from motiondb.raw.description import describe_motion
from motiondb.raw.ingest import ingest_motion
from motiondb.raw.loader import load_object, load_subject
from motiondb.raw.planning import planned_inputs
from motiondb.sample.writer import write_scale_sample
from motiondb.taxonomy import load_tree

MOTION = "walk_00000"


@pytest.fixture()
def raw(tmp_path: Path) -> Path:
    write_scale_sample(tmp_path, 1, seconds=0.3, video=False)
    return tmp_path


def _edit(raw: Path, **fields: object) -> None:
    path = raw / "motions" / MOTION / "motion.yaml"
    doc = yaml.safe_load(path.read_text())
    doc.update(fields)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def _describe(raw: Path):
    return describe_motion(raw, MOTION, load_tree().resolve, lambda s: privacy.private_values_of(
        s, load_subject(raw, s).private))


def _ingest(raw: Path):
    return ingest_motion(raw, MOTION,
                         marker_sets={n: s.labels for n, s in load_marker_sets().items()},
                         object_model=lambda o: load_object(raw, o),
                         subject=lambda s: load_subject(raw, s))


def test_tags_resolve_to_node_ids_and_the_comment_is_kept(raw: Path) -> None:
    _edit(raw, tags=["walk", "speed/slow"], comment="Slow walk.")
    found = _describe(raw)
    tree = load_tree()
    assert found.status == "ok" and found.error is None
    assert found.tags == tuple(sorted({tree.resolve("walk"), tree.resolve("speed/slow")}))
    assert found.comment == "Slow walk."


def test_an_unknown_tag_fails_the_description_only(raw: Path) -> None:
    _edit(raw, tags=["walk", "speed/fastest"], comment="Fast.")
    found = _describe(raw)
    assert found.status == "failed"
    assert found.error.endswith("motion.yaml: tags[1]: no node matches; did you mean: "
                                "modalities/speed/fast, modalities/speed/slow?")
    assert found.tags == (load_tree().resolve("walk"),) and found.comment == "Fast."
    assert _ingest(raw).manifest.status == "ok"  # ingestion does not read the tags


def test_description_fields_are_checked_against_the_schema(raw: Path) -> None:
    _edit(raw, tags="walk", comment=3)
    found = _describe(raw)
    assert found.status == "failed" and (found.tags, found.comment) == ((), None)
    assert "tags: expected a list" in found.error and "comment: expected text" in found.error
    assert _ingest(raw).manifest.status == "ok"


def test_a_comment_naming_a_subject_is_not_kept(raw: Path) -> None:
    subject = yaml.safe_load((raw / "motions" / MOTION / "motion.yaml").read_text())[
        "subjects"][0]["id"]
    name = load_subject(raw, subject).private["name"]
    _edit(raw, comment=f"Walk of {name.upper()}.")
    found = _describe(raw)
    assert found.status == "failed" and found.comment is None and found.tags
    assert found.error == (f"privacy gate: motions/{MOTION}/motion.yaml: comment: contains "
                           f"subject {subject}'s private.name; not publishable")


def test_an_unreadable_motion_file_is_left_to_ingestion(raw: Path) -> None:
    (raw / "motions" / MOTION / "motion.yaml").write_text("subjects: [\n")
    found = _describe(raw)
    assert found.status == "skipped" and found.tags == ()
    assert _ingest(raw).manifest.status == "failed"


def test_the_capture_digest_ignores_the_description(raw: Path) -> None:
    before = planned_inputs(raw, MOTION).capture
    _edit(raw, tags=["run"], comment="Another comment.")
    assert planned_inputs(raw, MOTION).capture == before
    _edit(raw, date="2020-01-01")
    assert planned_inputs(raw, MOTION).capture != before
