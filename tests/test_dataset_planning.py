"""The loader's planning helpers (rules/common.smk plans the workflow with them): the motion
folders, the raw files a motion reads, the metadata files, the layout problems. They must never
raise, whatever the raw folder holds, and never name a file outside it."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest
import yaml
from test_dataset import FILES, GRASP, WALK, edit, write_dataset

from motiondb.errors import DatasetError
from motiondb.raw import planning
from motiondb.raw.loader import load_dataset
from motiondb.raw.planning import (
    PlanCache,
    definition_files,
    layout_problems,
    motion_folders,
    motion_source,
    planned_inputs,
)
from motiondb.resources import PROJECT_ROOT, SCHEMA_DIR


@pytest.fixture
def root(tmp_path: Path) -> Path:
    return write_dataset(tmp_path / "raw")


def test_motion_folders_are_the_motions_and_the_rejected_folders(root: Path) -> None:
    for name in ("UPPER", "walk\n", ".hidden-motion"):
        (root / "motions" / name).mkdir()
    (root / "motions/notes.txt").write_text("not a motion")
    (root / "motions/away").symlink_to("/tmp")

    found = motion_folders(root)

    assert found.ids == ("grasp_cup", "walk_01")
    assert found.folders["walk_01"] == root / "motions/walk_01"
    assert sorted(found.rejected) == ["UPPER", "away", "walk\n"]
    assert str(found.rejected["away"]).startswith(f"{root / 'motions/away/motion.yaml'}: "
                                                  "expected a motion folder inside")
    assert [str(e) for e in layout_problems(root)] == [
        str(found.rejected[name]) for name in ("UPPER", "away", "walk\n")
    ]
    assert sorted(p.message for p in load_dataset(root).problems) == sorted(
        str(e) for e in layout_problems(root)
    )


def test_motion_folders_of_a_folder_without_motions_are_none(tmp_path: Path) -> None:
    found = motion_folders(tmp_path / "missing")
    assert (found.ids, found.rejected) == ((), {})
    assert layout_problems(tmp_path / "missing") == []
    assert definition_files(tmp_path / "missing") == []


def test_planned_inputs_of_a_valid_motion(root: Path) -> None:
    (root / "motions/walk_01/video/cam1.blur.yaml").write_text("add: []\n")

    inputs = planned_inputs(root, "walk_01")

    folder = root / "motions/walk_01"
    assert inputs.files == (folder / "walk_01.c3d", folder / "video/cam1.mp4",
                            folder / "static.c3d")
    assert inputs.videos == (folder / "video/cam1.mp4", folder / "video/cam1.blur.yaml")
    assert inputs.definitions == (root / "subjects/s01.yaml",)
    grasp = planned_inputs(root, "grasp_cup")
    assert grasp.definitions == tuple(
        root / p for p in ("subjects/s02.yaml", "objects/cup.yaml", "objects/table.yaml")
    )


def test_planned_inputs_leave_out_what_the_loader_refuses(root: Path, tmp_path: Path) -> None:
    folder = root / "motions/walk_01"
    (folder / "passwd.txt").symlink_to("/etc/passwd")
    (folder / "subject.txt").symlink_to("../../subjects/s01.yaml")
    os.mkfifo(folder / "pipe.bin")
    (folder / "video/cam1.blur.yaml").symlink_to(tmp_path)
    (root / "subjects/s02.yaml").unlink()
    (root / "subjects/s02.yaml").symlink_to("/etc/hostname")

    def change(doc: dict) -> None:
        doc["files"] += [
            {"path": name, "kind": "other", "visibility": "public"}
            for name in ("passwd.txt", "subject.txt", "pipe.bin", "../grasp_cup/trial.c3d",
                         "/etc/passwd", "missing.c3d")
        ]
        doc["subjects"].append({"id": "s02", "marker_set": "kit"})
        doc["objects"] = [{"id": "../objects/cup"}, {"id": "table"}]

    edit(root, WALK, change)

    inputs = planned_inputs(root, "walk_01")

    assert inputs.files == (folder / "walk_01.c3d", folder / "video/cam1.mp4",
                            folder / "static.c3d")
    assert inputs.videos == (folder / "video/cam1.mp4",)
    assert inputs.definitions == (root / "subjects/s01.yaml", root / "objects/table.yaml")


@pytest.mark.parametrize(
    "content",
    [
        b"subjects: [\n",
        b"files: [{path: caf\xe9.c3d}]\n",
        b"files: " + b"[" * 50_000 + b"\n",
        b"[1, 2, 3]\n",
        b"files: 3\nsubjects: {id: s01}\n",
        b"files: [3, {path: 4}, {path: [a]}, {path: \"\\0\"}]\n"
        b"subjects: [{id: \"\\0\"}, {id: 5}]\n",
        b"x: &a [*a]\n",
        b"a: &l0 [1,1,1,1,1,1,1,1,1]\nb: &l1 [*l0,*l0,*l0,*l0,*l0,*l0,*l0,*l0,*l0]\n"
        b"c: &l2 [*l1,*l1,*l1,*l1,*l1,*l1,*l1,*l1,*l1]\nd: &l3 [*l2,*l2,*l2,*l2,*l2,*l2,*l2,*l2]\n"
        b"e: [*l3,*l3,*l3,*l3,*l3,*l3,*l3,*l3,*l3]\n",
        b"",
    ],
)
def test_planned_inputs_of_a_broken_motion_never_raise(root: Path, content: bytes) -> None:
    (root / WALK).write_bytes(content)

    inputs = planned_inputs(root, "walk_01")

    assert inputs.videos == ()
    assert all(p.is_relative_to(root) and p.is_file() for p in (*inputs.files,
                                                                 *inputs.definitions))


def test_planned_inputs_of_a_fifo_motion_file_never_block(root: Path) -> None:
    (root / GRASP).unlink()
    os.mkfifo(root / GRASP)

    planned = planned_inputs(root, "grasp_cup")
    assert planned[:3] == ((), (), ())
    assert planned.problem.endswith("motion.yaml: expected a regular file, found a FIFO "
                                    "(named pipe)")


def test_definition_files_are_those_the_loader_reads(root: Path) -> None:
    (root / "subjects/S03.yaml").write_text(FILES["subjects/s02.yaml"])
    (root / "subjects/s04.yaml").symlink_to("/etc/hostname")
    (root / "subjects/.s05.yaml").write_text(FILES["subjects/s02.yaml"])
    (root / "objects/meshes/extra.yaml").write_text("not a definition")

    assert definition_files(root) == [
        root / p for p in ("dataset.yaml", "objects/cup.yaml", "objects/table.yaml",
                           "subjects/s01.yaml", "subjects/s02.yaml")
    ]


def test_motion_source_is_the_checked_real_path(root: Path) -> None:
    (root / "sessions").mkdir()
    (root / "motions/walk_01/static.c3d").rename(root / "sessions/static.c3d")
    (root / "motions/walk_01/static.c3d").symlink_to("../../sessions/static.c3d")
    (root / "motions/walk_01/walk_01.c3d").unlink()
    (root / "motions/walk_01/walk_01.c3d").symlink_to("/etc/passwd")

    assert motion_source(root, "walk_01", "./static.c3d") == root / "sessions/static.c3d"
    video = motion_source(root, "walk_01", "video/cam1.mp4")
    assert video == root / "motions/walk_01/video/cam1.mp4"
    with pytest.raises(DatasetError, match=r"files\[0\]\.path: expected a file inside the raw "):
        motion_source(root, "walk_01", "walk_01.c3d")
    with pytest.raises(DatasetError, match=r"expected a file the motion lists, found 'other\.c3d'"):
        motion_source(root, "walk_01", "other.c3d")


def test_the_motion_wildcard_is_the_schemas_id() -> None:
    """rules/common.smk constrains {motion} to the slug of config/schemas/dataset.yaml."""
    smk = (PROJECT_ROOT / "rules/common.smk").read_text()
    constraint = re.search(r'motion=r"(.+)",', smk).group(1)
    slug = yaml.safe_load((SCHEMA_DIR / "dataset.yaml").read_text())["$defs"]["slug"]["pattern"]
    assert slug == f"^{constraint}$(?!\\n)"


def _edits(root: Path, outside: Path) -> list:
    """Edits that change what planning finds (each applied after the previous ones)."""
    folder = root / "motions/walk_01"

    def rename_file() -> None:
        doc = yaml.safe_load((folder / "motion.yaml").read_text())
        doc["files"][0]["path"] = "moved.c3d"
        (folder / "walk_01.c3d").rename(folder / "moved.c3d")
        (folder / "motion.yaml").write_text(yaml.safe_dump(doc))

    def link_outside() -> None:
        (folder / "moved.c3d").unlink()
        (outside / "moved.c3d").write_bytes(b"c3d")
        (folder / "moved.c3d").symlink_to(outside / "moved.c3d")

    def link_inside() -> None:
        (folder / "moved.c3d").unlink()
        (folder / "moved.c3d").symlink_to("static.c3d")

    def retarget_link() -> None:
        (folder / "static.c3d").rename(folder / "static.bak")
        os.mkdir(folder / "static.c3d")  # the link now leads to a folder

    return [
        lambda: (folder / "video/cam1.blur.yaml").write_text("add: []\n"),
        lambda: (folder / "video/cam1.blur.yaml").unlink(),
        rename_file,
        link_outside,
        link_inside,
        retarget_link,
        lambda: (root / "subjects/s01.yaml").unlink(),
        lambda: (folder / "motion.yaml").write_text("subjects: [\n"),
    ]


def test_the_plan_cache_gives_what_planning_finds_after_every_edit(root: Path,
                                                                   tmp_path: Path) -> None:
    """An entry kept between plans is used only while nothing it looked at changed."""
    state = tmp_path / "planning.state.json"
    outside = tmp_path / "outside"
    outside.mkdir()
    ids = ("grasp_cup", "walk_01")
    first = PlanCache(root, state)
    assert [first.planned(m) for m in ids] == [planned_inputs(root, m) for m in ids]
    first.save(ids)
    for number, edit_files in enumerate(_edits(root, outside)):
        edit_files()
        cache = PlanCache(root, state)
        assert cache.planned("walk_01") == planned_inputs(root, "walk_01"), number
        assert cache.planned("grasp_cup") == planned_inputs(root, "grasp_cup"), number
        cache.save(ids)


def test_an_unchanged_dataset_is_planned_from_the_cache(root: Path, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    state = tmp_path / "planning.state.json"
    first = PlanCache(root, state)
    expected = first.planned("walk_01")
    first.save(["walk_01"])
    calls = []
    monkeypatch.setattr(planning, "planned_inputs", lambda *a: calls.append(a))
    again = PlanCache(root, state)
    assert again.planned("walk_01") == expected and calls == []
    assert PlanCache(tmp_path / "elsewhere", state)._entries == {}  # another raw folder
    state.write_text("{not json")
    assert PlanCache(root, state)._entries == {}


def test_a_garbled_plan_cache_entry_is_planned_again(root: Path, tmp_path: Path) -> None:
    state = tmp_path / "planning.state.json"
    state.write_text(json.dumps({"format": 1, "root": str(root),
                                 "motions": {"walk_01": {"watched": 3}}}))
    assert PlanCache(root, state).planned("walk_01") == planned_inputs(root, "walk_01")
