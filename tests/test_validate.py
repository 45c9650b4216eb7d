"""`motiondb validate RAW`: every problem and a summary, the exit status, --json, --deep; and the
short report the workflow's planning prints (motiondb.raw.messages.problems_report)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml

from motiondb.cli import main
from motiondb.raw.loader import validate_dataset
from motiondb.raw.messages import printable, problems_report
from motiondb.sample.writer import write_scale_sample


@pytest.fixture(scope="module")
def walks(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three short walks with real C3D files (written once; tests work on copies)."""
    root = tmp_path_factory.mktemp("walks") / "raw"
    write_scale_sample(root, 3, seconds=0.5)
    return root


@pytest.fixture
def raw(walks: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(walks, tmp_path / "raw", symlinks=True))


def _edit(raw: Path, motion: str, change) -> Path:
    path = raw / "motions" / motion / "motion.yaml"
    doc = yaml.safe_load(path.read_text())
    change(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str]]:
    status = main(["validate", *args])
    return status, capsys.readouterr().out.splitlines()


def test_a_valid_dataset_exits_0(raw: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, lines = _run(capsys, str(raw))

    assert status == 0
    assert lines == [f"{raw}: 3 valid motion(s), 3 subject(s), 6 object(s); valid"]


def test_every_problem_is_printed_and_the_status_is_1(
    raw: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first = _edit(raw, "walk_00000", lambda d: d["subjects"][0].update(id="s1"))
    second = _edit(raw, "walk_00001", lambda d: d.update(tags=["walk", "wlak"]))
    (raw / "motions/walk_00002/leak.txt").symlink_to("/etc/passwd")
    third = _edit(raw, "walk_00002", lambda d: d["files"].append(
        {"path": "leak.txt", "kind": "other", "visibility": "public"}))

    status, lines = _run(capsys, str(raw))

    assert status == 1
    assert [line.split(": ")[:2] for line in lines[:3]] == [
        [str(first), "subjects[0].id"], [str(second), "tags[1]"], [str(third), "files[2].path"]
    ]
    assert "did you mean 's01'" in lines[0] and "found a link to /etc/passwd" in lines[2]
    assert lines[3] == f"{raw}: 0 valid motion(s), 3 subject(s), 6 object(s); 3 problem(s) in " \
                       "3 file(s)"


def test_json_lists_file_field_and_problem(raw: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _edit(raw, "walk_00001", lambda d: d["files"][0].update(visibility="publik"))

    status, lines = _run(capsys, str(raw), "--json")

    report = json.loads("\n".join(lines))
    assert status == 1
    assert (report["status"], report["motions"], report["subjects"]) == ("problems", 2, 3)
    assert report["problems"] == [{
        "file": str(path),
        "field": "files[0].visibility",
        "problem": "expected one of 'public', 'protected', 'internal', found text 'publik'; did "
                   "you mean 'public'?",
        "message": f"{path}: files[0].visibility: expected one of 'public', 'protected', "
                   "'internal', found text 'publik'; did you mean 'public'?",
    }]


def test_an_unusable_dataset_exits_2(raw: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (raw / "dataset.yaml").unlink()

    status, lines = _run(capsys, str(raw))
    assert status == 2
    assert lines == [f"{raw / 'dataset.yaml'}: expected a file here, found none",
                     f"{raw}: unusable, 1 problem(s) in 1 file(s)"]
    status, lines = _run(capsys, str(raw), "--json")
    assert status == 2 and json.loads("\n".join(lines))["status"] == "unusable"


def test_deep_reads_the_c3d_files(raw: Path, capsys: pytest.CaptureFixture[str]) -> None:
    c3d = raw / "motions/walk_00001/walk_00001.c3d"
    c3d.write_bytes(c3d.read_bytes()[:1500])

    assert _run(capsys, str(raw))[0] == 0
    status, lines = _run(capsys, str(raw), "--deep")

    assert status == 1
    assert len(lines) == 2 and lines[0].startswith(f"{c3d}: ")


def test_names_a_terminal_would_not_show_are_escaped(
    raw: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (raw / "motions/walk_00000").rename(raw / "motions/walk\u202e00000\n")

    status, lines = _run(capsys, str(raw))

    assert status == 1
    assert lines[0].startswith(f"{raw}/motions/walk\\u202e00000\\n/motion.yaml: expected the "
                               "folder name (the motion id) to be an id")
    assert printable("tab\there é") == "tab\\there é"


def test_the_planning_report_is_short(raw: Path) -> None:
    assert problems_report(raw, validate_dataset(raw)) == ""
    for motion in ("walk_00000", "walk_00001", "walk_00002"):
        _edit(raw, motion, lambda d: d.update(date="yesterday"))

    report = problems_report(raw, validate_dataset(raw), limit=2).splitlines()

    assert report[0] == (
        f"MotionDB: the raw dataset {raw} has 3 problem(s); the motions concerned fail, the "
        f"others run (`motiondb validate {raw}` lists them all):"
    )
    assert [line.split(": ")[1:3] for line in report[1:3]] == [
        ["date", "expected the recording date as YYYY-MM-DD, found text 'yesterday'"]] * 2
    assert report[3:] == ["  ... and 1 more"]
