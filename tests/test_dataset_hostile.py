"""The raw dataset loader against hostile inputs: links, special files, YAML bombs, deep nesting,
huge numbers, odd names. Each test is a finding (issue 14, or the metadata fuzzer) that the
loader once got wrong: a followed link, a hang, a crash, a silently dropped motion.

The tests use the loader's long-standing API only (`load_dataset`, `load_motion`, ...); the
planning helpers are tested in test_dataset_planning.py. Inputs that could hang or exhaust a
loader are loaded in a child process under a time and an address-space limit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from test_dataset import FILES, GRASP, WALK, edit, write_dataset

from motiondb.errors import DatasetError
from motiondb.raw.loader import (
    load_dataset,
    load_motion,
    load_object,
    load_subject,
    validate_dataset,
)

SECRET = "Jane Roe"  # the private name of subjects/s01.yaml in FILES


@pytest.fixture
def root(tmp_path: Path) -> Path:
    return write_dataset(tmp_path / "raw")


def _add_file(root: Path, motion: str, entry: dict) -> None:
    edit(root, f"motions/{motion}/motion.yaml", lambda d: d["files"].append(entry))


def _problems_of(root: Path, relative: str) -> list[str]:
    """The messages about root/relative."""
    return [m for m in validate_dataset(root) if m.startswith(f"{root / relative}: ")]


def _motion_ids(root: Path) -> list[str]:
    return [m.id for m in load_dataset(root).motions]


def _in_child(root: Path, timeout_s: float = 30, memory_mb: int = 2048) -> list[str]:
    """validate_dataset(root) in a child process (time and address-space limits), which must
    finish cleanly."""
    code = (
        "import json, resource, sys\n"
        f"resource.setrlimit(resource.RLIMIT_AS, ({memory_mb << 20}, {memory_mb << 20}))\n"
        "from motiondb.raw.loader import validate_dataset\n"
        "print(json.dumps(validate_dataset(sys.argv[1])))\n"
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    try:
        run = subprocess.run([sys.executable, "-c", code, str(root)], capture_output=True,
                             text=True, timeout=timeout_s, env=env)
    except subprocess.TimeoutExpired:
        pytest.fail(f"the loader hung (> {timeout_s} s)")
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout)


# --- links and special files --------------------------------------------------------------------


@pytest.mark.parametrize("target", ["/etc/passwd", "/proc/self/environ", "/dev/zero"])
def test_a_link_leaving_the_raw_folder_is_refused(root: Path, target: str) -> None:
    (root / "motions/walk_01/leak.txt").symlink_to(target)
    _add_file(root, "walk_01", {"path": "leak.txt", "kind": "other", "visibility": "public"})

    problems = _problems_of(root, WALK)

    assert len(problems) == 1, problems
    assert problems[0].startswith(f"{root / WALK}: files[2].path: expected a file inside the raw "
                                  f"dataset folder {root}, found a link to ")
    assert _motion_ids(root) == ["grasp_cup"]
    with pytest.raises(DatasetError, match="found a link to /"):
        load_motion(root, "walk_01")


def test_a_link_to_a_subject_file_is_refused_without_showing_it(root: Path) -> None:
    (root / "motions/walk_01/notes.txt").symlink_to("../../subjects/s01.yaml")
    _add_file(root, "walk_01", {"path": "notes.txt", "kind": "other", "visibility": "public"})

    problems = _problems_of(root, WALK)

    assert problems == [
        f"{root / WALK}: files[2].path: expected a data file, found subjects/s01.yaml, a file of "
        "subjects/ (subject details are private)"
    ]
    assert not any(SECRET in m for m in validate_dataset(root))


@pytest.mark.parametrize(
    ("target", "what"),
    [
        ("../../dataset.yaml", "dataset.yaml, the dataset description"),
        ("../../objects/table.obj", "objects/table.obj, a file of objects/"),
        ("../grasp_cup/motion.yaml", "motions/grasp_cup/motion.yaml, a motion description"),
    ],
)
def test_a_link_to_metadata_is_refused(root: Path, target: str, what: str) -> None:
    (root / "motions/walk_01/extra.txt").symlink_to(target)
    _add_file(root, "walk_01", {"path": "extra.txt", "kind": "other", "visibility": "public"})

    assert any(f"files[2].path: expected a data file, found {what}" in m
               for m in _problems_of(root, WALK))


def test_a_link_cannot_publish_another_motions_internal_file(root: Path) -> None:
    (root / "motions/walk_01/plates.csv").symlink_to("../grasp_cup/plates.csv")  # internal there
    _add_file(root, "walk_01", {"path": "plates.csv", "kind": "force", "visibility": "public"})

    assert _problems_of(root, WALK) == [
        f"{root / WALK}: files[2].path: expected visibility 'internal' or stricter for a link to "
        "motions/grasp_cup/plates.csv, which motion 'grasp_cup' lists as 'internal'; found "
        "'public'"
    ]
    with pytest.raises(DatasetError, match="lists as 'internal'"):
        load_motion(root, "walk_01")


@pytest.mark.parametrize("broken", [False, True])
def test_a_link_into_a_rejected_motion_folder_is_checked(root: Path, broken: bool) -> None:
    (root / "motions/grasp_cup").rename(root / "motions/Grasp Cup")
    if broken:
        (root / "motions/Grasp Cup/motion.yaml").write_text("files: [\n")
    (root / "motions/walk_01/plates.csv").symlink_to("../Grasp Cup/plates.csv")
    _add_file(root, "walk_01", {"path": "plates.csv", "kind": "force", "visibility": "public"})

    (problem,) = _problems_of(root, WALK)

    expected = "expected a file of a readable motion, found a link to motions/Grasp Cup/" \
               "plates.csv in motion 'Grasp Cup', whose motion.yaml cannot be read" if broken \
        else "which motion 'Grasp Cup' lists as 'internal'; found 'public'"
    assert expected in problem


def test_a_shared_static_trial_links_to_another_motions_file(root: Path) -> None:
    (root / "motions/grasp_cup/static.c3d").symlink_to("../walk_01/static.c3d")
    edit(root, GRASP, lambda d: d["subjects"][0].update(static_trial="static.c3d"))

    dataset = load_dataset(root)

    assert dataset.problems == ()
    grasp = dataset.motions[0]
    assert grasp.subjects[0].static_trial is not None
    assert grasp.subjects[0].static_trial.source == root / "motions/walk_01/static.c3d"


def test_a_link_inside_the_raw_folder_gives_the_real_path_as_source(root: Path) -> None:
    (root / "sessions").mkdir()
    (root / "sessions/calibration.c3d").write_bytes(b"")
    (root / "motions/walk_01/walk_01.c3d").unlink()
    (root / "motions/walk_01/walk_01.c3d").symlink_to("../../sessions/calibration.c3d")

    walk = load_motion(root, "walk_01")

    assert walk.c3d.path == "walk_01.c3d"
    assert walk.c3d.source == root / "sessions/calibration.c3d"
    assert not walk.c3d.source.is_symlink()


def test_a_link_to_a_file_listed_by_the_same_motion_is_a_repetition(root: Path) -> None:
    (root / "motions/walk_01/copy.c3d").symlink_to("walk_01.c3d")
    _add_file(root, "walk_01", {"path": "copy.c3d", "kind": "other", "visibility": "public"})

    assert _problems_of(root, WALK) == [
        f"{root / WALK}: files[2].path: expected a unique file, found 'copy.c3d' a link to it "
        "(first at files[0].path)"
    ]


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda p: os.mkfifo(p), "expected a regular file, found a FIFO (named pipe)"),
        (lambda p: p.mkdir(), "expected a regular file, found a folder"),
        (lambda p: p.symlink_to("nowhere.bin"),
         "expected an existing file, found a link to 'nowhere.bin', which does not exist"),
        (lambda p: p.symlink_to(p.name),
         "expected a readable file, found a loop of symbolic links"),
    ],
)
def test_listed_special_files_are_refused(root: Path, make, expected: str) -> None:
    make(root / "motions/walk_01/odd.bin")
    _add_file(root, "walk_01", {"path": "odd.bin", "kind": "other", "visibility": "internal"})

    assert _problems_of(root, WALK) == [f"{root / WALK}: files[2].path: {expected}"]


@pytest.mark.parametrize(
    "relative", [WALK, "subjects/s02.yaml", "objects/table.yaml", "dataset.yaml"]
)
@pytest.mark.parametrize(
    ("make", "found"), [(os.mkfifo, "a FIFO (named pipe)"), (Path.mkdir, "a folder")]
)
def test_a_special_file_for_a_yaml_file_is_refused_without_blocking(
    root: Path, relative: str, make, found: str
) -> None:
    (root / relative).unlink()
    make(root / relative)

    messages = _in_child(root, timeout_s=20)

    assert f"{root / relative}: expected a regular file, found {found}" in messages


def test_a_yaml_file_linked_from_outside_is_not_read(root: Path, tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere.yaml"
    outside.write_text((root / "subjects/s01.yaml").read_text())
    (root / "subjects/s01.yaml").unlink()
    (root / "subjects/s01.yaml").symlink_to(outside)

    expected = f"expected a file inside the raw dataset folder {root}, found a link to {outside}"
    assert _problems_of(root, "subjects/s01.yaml") == [f"{root / 'subjects/s01.yaml'}: {expected}"]
    with pytest.raises(DatasetError, match="found a link to"):
        load_subject(root, "s01")


@pytest.mark.parametrize("folder", ["subjects", "objects"])
def test_a_definition_folder_linked_from_outside_is_not_read(
    root: Path, tmp_path: Path, folder: str
) -> None:
    """Found by the metadata fuzzer: the files of a linked subjects/ were read from outside."""
    (root / folder).rename(tmp_path / folder)
    (root / folder).symlink_to(tmp_path / folder)

    dataset = load_dataset(root)

    assert (dataset.subjects if folder == "subjects" else dataset.objects) == ()
    expected = f"expected a file inside the raw dataset folder {root}, found a link to " \
               f"{tmp_path / folder}/"
    assert sum(expected in p.message for p in dataset.problems) == 2
    assert not any(SECRET in p.message for p in dataset.problems)


@pytest.mark.parametrize(
    ("relative", "target", "home"),
    [
        ("objects/table.yaml", "../motions/grasp_cup/plates.csv", "objects"),
        ("subjects/s02.yaml", "../objects/table.obj", "subjects"),
        (GRASP, "../walk_01/static.c3d", "motions/grasp_cup"),
    ],
)
def test_a_metadata_file_linked_to_a_data_file_is_not_read(
    root: Path, relative: str, target: str, home: str
) -> None:
    """Found by the metadata fuzzer: a definition read from a motion's (internal) file could
    publish its text as labels and messages."""
    ((root / relative).parent / target).write_text("label: internal text\n")
    (root / relative).unlink()
    (root / relative).symlink_to(target)

    real = (root / relative).resolve()
    assert _problems_of(root, relative) == [
        f"{root / relative}: expected a file inside {root / home}, found a link to {real}"
    ]
    assert not any("internal text" in m for m in validate_dataset(root))


@pytest.mark.parametrize(
    ("target", "expected"),
    [
        ("/etc/hostname", "expected a file inside the raw dataset folder"),
        ("../subjects/s01.yaml", "expected a mesh file inside"),
        ("table.yaml", "expected a mesh file, found the object file table.yaml"),
    ],
)
def test_a_mesh_must_stay_in_objects(root: Path, target: str, expected: str) -> None:
    (root / "objects/table.obj").unlink()
    (root / "objects/table.obj").symlink_to(target)

    assert any(f"{root / 'objects/table.yaml'}: mesh: {expected}" in m
               for m in validate_dataset(root))
    with pytest.raises(DatasetError, match="mesh: "):
        load_object(root, "table")


def test_a_motion_folder_linked_from_outside_is_reported(root: Path, tmp_path: Path) -> None:
    (root / "motions/grasp_cup").rename(tmp_path / "grasp_cup")
    (root / "motions/grasp_cup").symlink_to(tmp_path / "grasp_cup")

    assert _motion_ids(root) == ["walk_01"]
    assert _problems_of(root, GRASP) == [
        f"{root / GRASP}: expected a motion folder inside the raw dataset folder {root}, found a "
        f"link to {tmp_path / 'grasp_cup'}"
    ]
    with pytest.raises(DatasetError, match="expected a motion folder inside"):
        load_motion(root, "grasp_cup")


def test_a_motion_folder_linked_inside_the_raw_folder_is_a_motion(root: Path) -> None:
    (root / "captures").mkdir()
    (root / "motions/grasp_cup").rename(root / "captures/grasp_cup")
    (root / "motions/grasp_cup").symlink_to("../captures/grasp_cup")
    (root / "motions/grasp_again").symlink_to("grasp_cup")

    dataset = load_dataset(root)

    assert [m.id for m in dataset.motions] == ["grasp_cup", "walk_01"]
    assert dataset.motions[0].c3d.source == root / "captures/grasp_cup/trial.c3d"
    assert [p.message for p in dataset.problems] == [
        f"{root / 'motions/grasp_again/motion.yaml'}: expected a folder of its own, found a link "
        "to the folder of motion 'grasp_cup'"
    ]


# --- YAML within limits -------------------------------------------------------------------------

_LAUGHS = "x-anchors:\n" + "\n".join(
    [f"  l0: &l0 {json.dumps(['lol'] * 9)}"]
    + [f"  l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 10)]
) + "\n"
"""Anchors of a "billion laughs": *l9 stands for 9¹⁰ values."""


@pytest.mark.parametrize(
    ("relative", "text"),
    [
        (WALK, _LAUGHS + FILES[WALK].replace("tags: [walk]", "tags: [*l9, *l9]")),
        ("subjects/s02.yaml", _LAUGHS + FILES["subjects/s02.yaml"] + "private: {notes: *l9}\n"),
    ],
    ids=["tags", "private"],
)
def test_a_billion_laughs_is_refused_quickly(root: Path, relative: str, text: str) -> None:
    (root / relative).write_text(text)

    messages = _in_child(root, timeout_s=20)

    expected = f"{root / relative}: expected at most 20000 values (each use of an alias " \
               "counting as the values it repeats), found more at line 6, column 17"
    assert expected in messages, messages


def test_a_recursive_alias_is_refused(root: Path) -> None:
    (root / "subjects/s02.yaml").write_text(FILES["subjects/s02.yaml"] + "private: &p {me: *p}\n")

    messages = _in_child(root, timeout_s=20)

    assert any("subjects/s02.yaml: expected an alias of a complete value" in m for m in messages)


@pytest.mark.parametrize(
    ("relative", "text"),
    [
        ("subjects/s02.yaml", FILES["subjects/s02.yaml"] + "private:\n  x:\n    "
         + "- " * 20_000 + "x\n"),
        (WALK, FILES[WALK] + "comment2: " + "[" * 50_000 + "\n"),
        ("dataset.yaml", FILES["dataset.yaml"] + "extra: " + "{a: " * 5000 + "1" + "}" * 5000),
    ],
    ids=["20000-deep lists", "50000 brackets", "5000-deep mappings"],
)
def test_deep_nesting_is_refused(root: Path, relative: str, text: str) -> None:
    (root / relative).write_text(text)

    messages = _in_child(root, timeout_s=30)

    ours = f"{root / relative}: expected at most 32 levels of nested lists and mappings"
    libyaml = f"{root / relative}: expected valid YAML, found a syntax error"  # its 1000 levels
    assert any(
        m.startswith(ours) or (m.startswith(libyaml) and m.endswith("maximum nesting depth"))
        for m in messages
    ), messages


def test_a_file_too_large_is_refused(root: Path) -> None:
    (root / "subjects/s02.yaml").write_text(FILES["subjects/s02.yaml"] + "#" * (1 << 20))

    assert _problems_of(root, "subjects/s02.yaml") == [
        f"{root / 'subjects/s02.yaml'}: expected a metadata file of at most 1048576 bytes, found "
        "a larger one"
    ]


def test_many_values_are_refused(root: Path) -> None:
    many = "[" + ", ".join(f"{{n: {i}}}" for i in range(30_000)) + "]"
    (root / WALK).write_text(FILES[WALK].replace("tags: [walk]", f"tags: {many}"))

    messages = _in_child(root, timeout_s=20)

    assert any(m.startswith(f"{root / WALK}: expected at most 20000 values") for m in messages)


@pytest.mark.parametrize(
    ("relative", "old", "new", "field", "fragment"),
    [
        (WALK, "sync_offset_s: -0.25", "sync_offset_s: " + "9" * 401, "",
         "expected a number a float can hold (up to about 1.8e308), found an integer written "
         "with 401 digits at line 12, column 79"),
        (WALK, "sync_offset_s: -0.25", "sync_offset_s: 0x" + "f" * 5000, "",
         "found an integer written with 5002 digits"),
        (WALK, "sync_offset_s: -0.25", "sync_offset_s: 1.0e+300", "files[1].sync_offset_s: ",
         "expected a number (the offset in seconds between this file's clock and the C3D clock "
         "(t_file = t_c3d + sync_offset_s), at most a day either way) <= 86400"),
        ("objects/cup.yaml", "mass: 0.25", "mass: .inf", "mass: ",
         "expected a finite number, found inf"),
        ("subjects/s01.yaml", "height: 1.68", "height: " + "1" * 400, "",
         "found an integer written with 400 digits"),
        ("subjects/s01.yaml", "age: 29", "age: " + "1" * 300, "age: ",
         "expected a number (age at recording in years) <= 120, found a number of 300 digits"),
        ("subjects/s01.yaml", "email: jane.roe@example.org", "phone: 0x" + "f" * 4000, "",
         "found an integer written with 4002 digits"),
        ("objects/cup.yaml", "cup1: [0.0, 0.0, 0.1]", "cup1: [0.0, 0.0, 1.0e+300]",
         "markers.cup1[2]: ", "<= 100, found the number 1e+300"),
    ],
)
def test_huge_numbers_are_refused(
    root: Path, relative: str, old: str, new: str, field: str, fragment: str
) -> None:
    path = root / relative
    path.write_text(path.read_text().replace(old, new))

    messages = _in_child(root)

    assert any(m.startswith(f"{path}: {field}") and fragment in m for m in messages), messages


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("comment: !!timestamp nonsense", "found the tag '!!timestamp'"),
        ("comment: !!bool maybe", "found the tag '!!bool'"),
        ("comment: !!python/object/apply:os.system [true]", "found the tag '!!python/object/apply"),
        ("comment: !!binary aGVsbG8=", "found the tag '!!binary'"),
        ("comment: !!set {a, b}", "found the tag '!!set'"),
    ],
)
def test_tagged_values_are_refused(root: Path, text: str, fragment: str) -> None:
    (root / WALK).write_text(FILES[WALK].replace("comment: Straight walk.", text))

    (problem,) = _problems_of(root, WALK)
    assert "expected untagged values (quote text rather than tag it)" in problem
    assert fragment in problem


def test_a_tagged_string_is_text(root: Path) -> None:
    (root / WALK).write_text(FILES[WALK].replace("comment: Straight walk.", "comment: !!str 1.0"))

    assert load_motion(root, "walk_01").comment == "1.0"


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (b"sex: male\nheight: 1.80\nmass: 80\nprivate: {name: Jos\xe9}\n",
         "expected UTF-8 text, found the byte 0xe9 at line 4, column 20 (save the file as UTF-8)"),
        (b"sex: male\nheight: 1.80\nmass: 80\nprivate: {name: \x00}\n",
         "expected YAML text, found the control character U+0000 at line 4, column 17"),
    ],
)
def test_bytes_that_are_not_yaml_text_are_named_by_line(
    root: Path, data: bytes, expected: str
) -> None:
    (root / "subjects/s02.yaml").write_bytes(data)

    assert _problems_of(root, "subjects/s02.yaml") == [f"{root / 'subjects/s02.yaml'}: {expected}"]


# --- names and ids ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["UPPER", "café", "x..y", "walk\u202e01", "walk\n", "walk "])
def test_a_folder_that_is_not_a_motion_id_is_reported_not_dropped(root: Path, name: str) -> None:
    (root / "motions/walk_01").rename(root / "motions" / name)

    dataset = load_dataset(root)

    assert [m.id for m in dataset.motions] == ["grasp_cup"]
    assert [p.message for p in dataset.problems] == [
        f"{root / 'motions' / name / 'motion.yaml'}: expected the folder name (the motion id) to "
        f"be an id of 1-64 lower-case letters, digits, '-' or '_', starting and ending with a "
        f"letter or digit, found {name!r}"
    ]
    with pytest.raises(DatasetError, match="expected the folder name"):
        load_motion(root, name)


def test_hidden_motion_folders_are_skipped(root: Path) -> None:
    (root / "motions/.hidden-motion").mkdir()
    (root / "motions/.hidden-motion/motion.yaml").write_text("broken: [\n")

    assert validate_dataset(root) == []
    assert _motion_ids(root) == ["grasp_cup", "walk_01"]


def test_names_differing_only_in_case_are_reported(root: Path) -> None:
    (root / "subjects/S01.yaml").write_text(FILES["subjects/s02.yaml"])
    (root / "subjects/s02.yml").write_text(FILES["subjects/s02.yaml"])
    (root / "motions/Walk_01").mkdir()

    messages = validate_dataset(root)

    assert f"{root / 'subjects/S01.yaml'}: expected the file name (the subject id) to be an id " \
           "of 1-64 lower-case letters, digits, '-' or '_', starting and ending with a letter or " \
           "digit, found 'S01' (it differs from 's01' only in letter case)" in messages
    assert f"{root / 'subjects/s02.yml'}: expected the extension '.yaml', found 's02.yml' (the " \
           "file is not read)" in messages
    assert any(m.startswith(f"{root / 'motions/Walk_01/motion.yaml'}: ") and
               m.endswith("found 'Walk_01' (it differs from 'walk_01' only in letter case)")
               for m in messages)
    assert len(messages) == 3
    assert [s.id for s in load_dataset(root).subjects] == ["s01", "s02"]


def test_file_paths_differing_only_in_case_are_reported(root: Path) -> None:
    (root / "motions/walk_01/Walk_01.C3D").write_bytes(b"")
    _add_file(root, "walk_01", {"path": "Walk_01.C3D", "kind": "other", "visibility": "public"})

    assert _problems_of(root, WALK) == [
        f"{root / WALK}: files[2].path: expected a path that differs from files[0].path "
        "('walk_01.c3d') in more than letter case, found 'Walk_01.C3D' (the two collide on "
        "case-insensitive file systems)"
    ]


@pytest.mark.parametrize("path", ["walk_01.c3d\x00", "walk\u202e01.c3d", "a\nb.c3d", "a\u200bb"])
def test_paths_with_invisible_characters_are_refused(root: Path, path: str) -> None:
    edit(root, WALK, lambda d: d["files"][0].update(path=path))

    problems = _problems_of(root, WALK)

    assert any(f"files[0].path: expected a path without control or invisible characters, found "
               f"{path!r}" in m for m in problems), problems


def test_an_id_with_a_trailing_newline_is_not_an_id(root: Path) -> None:
    edit(root, "dataset.yaml", lambda d: d["institutions"][0].update(id="kit\n"))

    with pytest.raises(DatasetError, match=r"institutions\[0\]\.id: expected an id of 1-64"):
        load_dataset(root)


@pytest.mark.parametrize("subject", ["../subjects/s01", "s01\x00", "s01/../s01", "s\u202e01"])
def test_ids_in_yaml_that_are_not_ids_are_unknown(root: Path, subject: str) -> None:
    edit(root, WALK, lambda d: d["subjects"][0].update(id=subject))

    (problem,) = _problems_of(root, WALK)
    assert problem.startswith(f"{root / WALK}: subjects[0].id: expected a known subject (a file "
                              f"subjects/<id>.yaml), found {subject!r}")


def test_a_repeated_tag_names_its_field(root: Path) -> None:
    edit(root, GRASP, lambda d: d.update(tags=["grasp", "walking", "grasp"]))

    assert _problems_of(root, GRASP) == [
        f"{root / GRASP}: tags[2]: expected a unique tag, found 'grasp' again (first at tags[0])"
    ]


def test_many_problems_of_long_values_stay_short(root: Path) -> None:
    long_id = "x" * 100_000
    edit(root, WALK, lambda d: d["subjects"][0].update(id=long_id))
    edit(root, WALK, lambda d: d["files"][0].update(path="y" * 1000))

    problems = _problems_of(root, WALK)

    assert len(problems) == 3 and all(len(m) < 600 for m in problems), problems


def test_yaml_within_limits_loads(root: Path) -> None:
    """Aliases, merge keys and nesting below the limits are fine."""
    text = FILES["subjects/s01.yaml"].replace(
        "private:\n", "private:\n  base: &base {a: [1, 2, {b: [3, 4]}]}\n  copy: {<<: *base}\n"
    )
    (root / "subjects/s01.yaml").write_text(text)

    assert load_subject(root, "s01").private["copy"] == {"a": [1, 2, {"b": [3, 4]}]}
    assert yaml.safe_load(text)["private"]["copy"] == load_subject(root, "s01").private["copy"]
