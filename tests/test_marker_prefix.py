"""Subject label prefixes (``TakeoMonday:LFHD``): ingestion refuses a motion.yaml subject whose
prefix is missing or wrong, with the prefixes found and the line to write; ``inspect`` shows the
prefixes; no Python None reaches a message."""

from __future__ import annotations

import json
from datetime import date
from pathlib import Path

import numpy as np
import pytest

from motiondb.cli import main
from motiondb.errors import InputError
from motiondb.formats.c3d import C3DRecording, parse_c3d, read_c3d
from motiondb.formats.c3d_summary import marker_set_labels
from motiondb.formats.c3d_writer import c3d_bytes
from motiondb.raw.ingest import assign_markers
from motiondb.raw.records import MotionFile, MotionSpec, MotionSubject

MARKER_SETS = marker_set_labels()
CMU = MARKER_SETS["cmu"]


def _recording(labels: list[str], subjects: list[str]) -> C3DRecording:
    """A recording of the project's writer with these labels (10 frames, no gaps)."""
    rng = np.random.default_rng(3)
    points = rng.uniform(0.1, 1.5, (10, len(labels), 3))
    content = c3d_bytes(rate_hz=100.0, labels=labels, points_m=points, subject_names=subjects)
    return parse_c3d(content, "trial.c3d")


def _spec(*subjects: tuple[str, str, str]) -> MotionSpec:
    """Motion m1 with these (id, marker set, prefix) subjects and its C3D trial.c3d."""
    folder = Path("raw") / "motions" / "m1"
    return MotionSpec(
        id="m1",
        date=date(2024, 1, 1),
        session="2024-01-01",
        institution="kit",
        project="p",
        subjects=tuple(MotionSubject(s, marker_set, prefix) for s, marker_set, prefix in subjects),
        objects=(),
        tags=(),
        files=(MotionFile("trial.c3d", "c3d", "public", folder / "trial.c3d"),),
        folder=folder,
    )


@pytest.fixture(scope="module")
def takeo() -> C3DRecording:
    """The CMU marker set, every label prefixed ``TakeoMonday:`` (as CMU files are)."""
    return _recording([f"TakeoMonday:{label}" for label in CMU], ["TakeoMonday"])


@pytest.mark.parametrize("prefix", ["", "Takeo"])
def test_a_missing_or_wrong_prefix_is_refused_with_the_line_to_write(
    takeo: C3DRecording, prefix: str
) -> None:
    with pytest.raises(InputError) as info:
        assign_markers(takeo, _spec(("s01", "cmu", prefix)), {}, MARKER_SETS)
    error = info.value
    assert error.path == str(Path("raw/motions/m1/motion.yaml"))
    assert error.field == "subjects[0].prefix"
    assert f'in trial.c3d, no marker label carries its prefix "{prefix}"' in error.problem
    assert 'prefix "TakeoMonday": 41 markers, best marker set cmu (41 matched)' in error.problem
    assert error.problem.endswith(
        'write prefix: "TakeoMonday" under subjects[0] in motions/m1/motion.yaml'
    )


@pytest.mark.parametrize("prefix", ["TakeoMonday", "TakeoMonday:"])
def test_the_right_prefix_assigns_every_marker(takeo: C3DRecording, prefix: str) -> None:
    owner, facts, warnings = assign_markers(takeo, _spec(("s01", "cmu", prefix)), {}, MARKER_SETS)
    assert owner == ["s01"] * 41
    assert facts[0]["n_markers"] == 41 and facts[0]["detected_marker_set"] == "cmu"
    assert warnings == []


def test_a_second_subject_without_its_prefix_is_refused() -> None:
    kit = MARKER_SETS["kit"]
    recording = _recording([f"Ann:{m}" for m in kit] + [f"Bob:{m}" for m in kit], ["Ann", "Bob"])
    with pytest.raises(InputError) as info:
        assign_markers(recording, _spec(("a", "kit", "Ann"), ("b", "kit", "")), {}, MARKER_SETS)
    assert info.value.field == "subjects[1].prefix"
    assert 'prefix "Ann"' not in info.value.problem  # Ann's markers are taken
    assert info.value.problem.endswith('write prefix: "Bob" under subjects[1] in '
                                       "motions/m1/motion.yaml")


def test_labels_matching_no_marker_set_say_so_without_none() -> None:
    recording = _recording(["foo", "bar"], [])
    _, facts, warnings = assign_markers(recording, _spec(("s01", "cmu", "")), {}, MARKER_SETS)
    assert "subject s01: declared marker set 'cmu' but the labels match no known marker set" in (
        warnings)
    assert not any("None" in w for w in warnings)
    assert facts[0]["detected_marker_set"] is None  # null in the manifest, not a message


# --------------------------------------------------------------------------- real files


def test_cmu_file_without_its_prefix_is_refused(shared_data: Path) -> None:
    recording = read_c3d(shared_data / "c3d" / "wholebody" / "135_02.c3d")
    with pytest.raises(InputError, match='write prefix: "male" under subjects\\[0\\]'):
        assign_markers(recording, _spec(("cmu-02", "cmu", "")), {}, MARKER_SETS)


def test_hdm05_file_needs_its_prefix(shared_data: Path) -> None:
    """HDM05 labels its 41 markers ``Bastian:`` and three more (``*0`` …) with no prefix: the
    subject without a prefix would get only those three, which are no marker set's."""
    recording = read_c3d(shared_data / "c3d" / "wholebody" / "HDM_bd_05-01_01_120.c3d")
    with pytest.raises(InputError) as info:
        assign_markers(recording, _spec(("hdm", "cmu", "")), {}, MARKER_SETS)
    assert "its 3 markers with prefix \"\" share no label with marker set 'cmu'" in str(info.value)
    assert 'write prefix: "Bastian"' in str(info.value)
    owner, facts, _ = assign_markers(recording, _spec(("hdm", "cmu", "Bastian")), {}, MARKER_SETS)
    assert owner.count("hdm") == 41 and facts[0]["detected_marker_set"] == "cmu"


def test_inspect_shows_the_prefixes(shared_data: Path, capsys) -> None:
    path = shared_data / "c3d" / "wholebody" / "HDM_bd_05-01_01_120.c3d"
    assert main(["inspect", str(path), "--json"]) == 0
    prefixes = json.loads(capsys.readouterr().out)["prefixes"]
    assert prefixes == [
        {"prefix": "", "markers": 3, "marker_set": None, "matched": 0},
        {"prefix": "Bastian", "markers": 41, "marker_set": "cmu", "matched": 41},
    ]
    assert main(["inspect", str(path)]) == 0
    text = capsys.readouterr().out
    assert 'prefixes      1: labels are prefixed; a subject in motion.yaml needs its prefix, ' \
           'e.g. prefix: "Bastian"' in text
    assert "  Bastian:                 41 markers, best marker set cmu (41 matched)" in text
    assert "  (no prefix)              3 markers, no known marker set" in text


def test_inspect_shows_the_prefix_of_a_written_file(tmp_path: Path, capsys) -> None:
    path = tmp_path / "takeo.c3d"
    points = np.full((5, len(CMU), 3), 0.5)
    path.write_bytes(c3d_bytes(rate_hz=120.0, labels=[f"TakeoMonday:{m}" for m in CMU],
                               points_m=points, subject_names=["TakeoMonday"]))
    assert main(["inspect", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["prefixes"] == [
        {"prefix": "TakeoMonday", "markers": 41, "marker_set": "cmu", "matched": 41}]
    assert main(["inspect", str(path)]) == 0
    assert 'e.g. prefix: "TakeoMonday"' in capsys.readouterr().out
