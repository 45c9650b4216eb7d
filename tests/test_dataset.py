"""The raw dataset loader: a valid dataset, one test per kind of problem, isolation of problems."""

from __future__ import annotations

import difflib
import json
import shutil
import typing
from collections.abc import Callable
from datetime import date
from pathlib import Path
from typing import Any

import pytest
import yaml

from motiondb.errors import DatasetError, InputError
from motiondb.raw.loader import (
    load_dataset,
    load_motion,
    load_object,
    load_subject,
    validate_dataset,
)
from motiondb.raw.records import ANTHROPOMETRIC_NAMES, FileKind, ObjectKind, Sex, Visibility
from motiondb.resources import SCHEMA_DIR

FILES: dict[str, str] = {
    "dataset.yaml": """\
name: MotionDB sample
version: 1.0.0
license: CC-BY-4.0
citation:
  text: Roe, J. (2024). MotionDB sample dataset.
  doi: 10.5281/zenodo.1234567
institutions:
  - {id: kit, name: Karlsruhe Institute of Technology, country: DE}
  - {id: tum, name: Technical University of Munich, country: DE}
projects:
  - {id: everyday, name: Everyday activities, institution: kit}
description: Two subjects, a cup and a table.
homepage: https://example.org/motiondb
""",
    "subjects/s01.yaml": """\
sex: female
age: 29
height: 1.68
mass: 61.5
anthropometrics:
  thigh: 430
  shank: 410
  hand_length: 180
  foot: null
private:
  name: Jane Roe
  email: jane.roe@example.org
""",
    "subjects/s02.yaml": """\
sex: male
height: 1.80
mass: 80
""",
    "objects/cup.yaml": """\
label: cup
kind: manipulated
mesh: meshes/cup.obj
mass: 0.25
markers:
  cup2: [0.04, 0.0, 0.1]
  cup1: [0.0, 0.0, 0.1]
  cup3: [0.0, 0.04, 0.05]
""",
    "objects/meshes/cup.obj": "o cup\n",
    "objects/table.yaml": """\
label: kitchen table
kind: environment
mesh: table.obj
markers:
  t1: [0, 0, 0.75]
  t2: [1.2, 0, 0.75]
  t3: [0, 0.8, 0.75]
""",
    "objects/table.obj": "o table\n",
    "motions/walk_01/motion.yaml": """\
subjects:
  - id: s01
    marker_set: kit
    static_trial: static.c3d
tags: [walk]
date: 2023-05-04
institution: kit
project: everyday
comment: Straight walk.
files:
  - {path: walk_01.c3d, kind: c3d, visibility: public}
  - {path: video/cam1.mp4, kind: video, visibility: protected, sync_offset_s: -0.25, camera: c1}
""",
    "motions/walk_01/walk_01.c3d": "",
    "motions/walk_01/static.c3d": "",
    "motions/walk_01/video/cam1.mp4": "",
    "motions/grasp_cup/motion.yaml": """\
subjects:
  - {id: s02, marker_set: kit}
objects:
  - {id: cup, prefix: "cup:"}
  - {id: table}
tags: [grasp, walking]
date: 2024-01-31
institution: tum
project: everyday
files:
  - {path: trial.c3d, kind: c3d, visibility: public}
  - {path: plates.csv, kind: force, visibility: internal, sync_offset_s: 0}
""",
    "motions/grasp_cup/trial.c3d": "",
    "motions/grasp_cup/plates.csv": "",
}

WALK = "motions/walk_01/motion.yaml"
GRASP = "motions/grasp_cup/motion.yaml"


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """A minimal valid raw dataset: 2 subjects, 2 objects, 2 motions."""
    return write_dataset(tmp_path / "raw")


def write_dataset(root: Path) -> Path:
    for relative, text in FILES.items():
        (root / relative).parent.mkdir(parents=True, exist_ok=True)
        (root / relative).write_text(text, encoding="utf-8")
    return root


def edit(root: Path, relative: str, change: Callable[[dict[str, Any]], object]) -> None:
    """Apply `change` to the YAML document in root/relative and write it back."""
    path = root / relative
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    change(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")


def fake_resolver(tree: dict[str, str]) -> Callable[[str], str]:
    """A stand-in for taxonomy.Tree.resolve: term -> node id, InputError with suggestions."""

    def resolve(term: str) -> str:
        if term not in tree:
            close = difflib.get_close_matches(term, sorted(tree), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise InputError("taxonomy/tree.yaml", f"unknown term {term!r}{hint}")
        return tree[term]

    return resolve


# --- a valid dataset ----------------------------------------------------------------------------


def test_valid_dataset_loads_with_values_in_si_units(root: Path) -> None:
    dataset = load_dataset(root)

    assert dataset.problems == ()
    assert validate_dataset(root) == []
    assert dataset.info.version == "1.0.0"
    assert dataset.info.citation.doi == "10.5281/zenodo.1234567"
    assert [i.id for i in dataset.info.institutions] == ["kit", "tum"]
    assert dataset.info.projects[0].institution == "kit"

    assert [s.id for s in dataset.subjects] == ["s01", "s02"]
    jane = dataset.subject("s01")
    assert (jane.sex, jane.age_years, jane.height_m, jane.mass_kg) == ("female", 29.0, 1.68, 61.5)
    assert jane.anthropometrics.thigh_m == pytest.approx(0.430)
    assert jane.anthropometrics.hand_length_m == pytest.approx(0.180)
    assert jane.anthropometrics.foot_m is None
    assert jane.anthropometrics.knee_width_m is None
    assert isinstance(dataset.subject("s02").mass_kg, float)

    cup = dataset.object_model("cup")
    assert [m.name for m in cup.markers] == ["cup1", "cup2", "cup3"]
    assert cup.markers[1].position_m == (0.04, 0.0, 0.1)
    assert (cup.kind, cup.mass_kg, cup.mesh) == ("manipulated", 0.25, "meshes/cup.obj")
    assert cup.mesh_source == root / "objects/meshes/cup.obj"
    assert dataset.object_model("table").kind == "environment"

    assert [m.id for m in dataset.motions] == ["grasp_cup", "walk_01"]
    walk = dataset.motions[1]
    assert walk.date == date(2023, 5, 4)
    assert (walk.institution, walk.project, walk.tags) == ("kit", "everyday", ("walk",))
    assert walk.c3d.path == "walk_01.c3d"
    assert walk.c3d.source == root / "motions/walk_01/walk_01.c3d"
    video = walk.files[1]
    assert (video.kind, video.visibility, video.sync_offset_s, video.camera) == (
        "video",
        "protected",
        -0.25,
        "c1",
    )
    static = walk.subjects[0].static_trial
    assert static is not None and static.source == root / "motions/walk_01/static.c3d"
    grasp = dataset.motions[0]
    assert [(o.id, o.prefix) for o in grasp.objects] == [("cup", "cup:"), ("table", "")]
    assert grasp.subjects[0].prefix == ""
    assert grasp.files[1].sync_offset_s == 0.0 and isinstance(grasp.files[1].sync_offset_s, float)


def test_load_motion_reads_one_motion_and_only_what_it_needs(root: Path) -> None:
    (root / "subjects/s02.yaml").write_text("sex: [\n")  # broken, but walk_01 does not use s02

    walk = load_motion(root, "walk_01")

    assert walk == load_dataset(root).motions[0]
    assert load_subject(root, "s01").height_m == 1.68
    assert load_object(root, "cup").label == "cup"


def test_loading_is_deterministic(root: Path) -> None:
    edit(root, WALK, lambda d: d.update(date="yesterday", project="daily"))
    edit(root, GRASP, lambda d: d["files"].pop(0))

    assert load_dataset(root) == load_dataset(root)
    messages = validate_dataset(root)
    assert messages == validate_dataset(root)
    assert messages == sorted(messages, key=lambda m: m.split(": ")[0])


# --- one test per kind of problem ---------------------------------------------------------------


def _rename_walk(root: Path) -> None:
    (root / "motions/walk_01").rename(root / "motions/Walk 01")


def _duplicate_key(root: Path) -> None:
    path = root / "subjects/s02.yaml"
    path.write_text(path.read_text() + "sex: female\n")


def _clash_marker_labels(root: Path) -> None:
    edit(root, GRASP, lambda d: d["objects"][0].update(prefix=""))
    edit(root, "objects/table.yaml", lambda d: d["markers"].update(cup1=[1, 1, 0.75]))


CASES: dict[str, tuple[Callable[[Path], object], str, str, list[str]]] = {
    # name: (change, file, field, fragments of the problem)
    "wrong type": (
        lambda r: edit(r, "subjects/s01.yaml", lambda d: d.update(height="1,75")),
        "subjects/s01.yaml",
        "height",
        ["expected a number (body height in metres)", "found text '1,75'"],
    ),
    "number for text": (
        lambda r: edit(r, WALK, lambda d: d["subjects"][0].update(marker_set=53)),
        WALK,
        "subjects[0].marker_set",
        ["expected text", "found the number 53", "quote the value"],
    ),
    "missing required field": (
        lambda r: edit(r, WALK, lambda d: d["subjects"][0].pop("marker_set")),
        WALK,
        "subjects[0].marker_set",
        ["required field is missing", "expected the name of the marker set worn"],
    ),
    "bad enum": (
        lambda r: edit(r, "subjects/s01.yaml", lambda d: d.update(sex="f")),
        "subjects/s01.yaml",
        "sex",
        ["expected one of 'female', 'male', 'other', 'unknown'", "found text 'f'"],
    ),
    "bad enum with suggestion": (
        lambda r: edit(r, WALK, lambda d: d["files"][0].update(visibility="publik")),
        WALK,
        "files[0].visibility",
        ["expected one of 'public', 'protected', 'internal'", "did you mean 'public'?"],
    ),
    "unknown field with suggestion": (
        lambda r: edit(r, "subjects/s02.yaml", lambda d: d.update(heigth=d.pop("height"))),
        "subjects/s02.yaml",
        "heigth",
        ["unknown field; did you mean 'height'?"],
    ),
    "unknown subject, other case": (
        lambda r: edit(r, WALK, lambda d: d["subjects"][0].update(id="S01")),
        WALK,
        "subjects[0].id",
        ["found 'S01'; did you mean 's01'?"],
    ),
    "unknown subject": (
        lambda r: edit(r, WALK, lambda d: d["subjects"][0].update(id="s1")),
        WALK,
        "subjects[0].id",
        ["expected a known subject (a file subjects/<id>.yaml), found 's1'", "did you mean 's01'"],
    ),
    "unknown object": (
        lambda r: edit(r, GRASP, lambda d: d["objects"][1].update(id="tabel")),
        GRASP,
        "objects[1].id",
        ["found 'tabel'", "did you mean 'table'?"],
    ),
    "unknown institution": (
        lambda r: edit(r, GRASP, lambda d: d.update(institution="tu")),
        GRASP,
        "institution",
        ["expected a known institution (in dataset.yaml), found 'tu'", "did you mean 'tum'"],
    ),
    "missing file": (
        lambda r: edit(r, WALK, lambda d: d["files"][0].update(path="walk_1.c3d")),
        WALK,
        "files[0].path",
        ["expected an existing file", "found no file 'walk_1.c3d'", "did you mean 'walk_01.c3d'?"],
    ),
    "missing static trial": (
        lambda r: (r / "motions/walk_01/static.c3d").unlink(),
        WALK,
        "subjects[0].static_trial",
        ["found no file 'static.c3d'"],
    ),
    "path leaving the motion folder": (
        lambda r: edit(r, WALK, lambda d: d["files"][1].update(path="../grasp_cup/trial.c3d")),
        WALK,
        "files[1].path",
        ["expected a path inside", "(no '..')"],
    ),
    "two c3d files": (
        lambda r: edit(
            r,
            WALK,
            lambda d: d["files"].append(
                {"path": "static.c3d", "kind": "c3d", "visibility": "internal"}
            ),
        ),
        WALK,
        "files",
        [
            "expected exactly one file of kind 'c3d', found 2: files[0] ('walk_01.c3d'), "
            "files[2] ('static.c3d')",
            "static trial belongs in subjects[].static_trial",
        ],
    ),
    "no c3d file": (
        lambda r: edit(r, GRASP, lambda d: d["files"][0].update(kind="other")),
        GRASP,
        "files",
        ["expected exactly one file of kind 'c3d', found none"],
    ),
    "video without sync offset": (
        lambda r: edit(r, WALK, lambda d: d["files"][1].pop("sync_offset_s")),
        WALK,
        "files[1].sync_offset_s",
        ["required field is missing", "t_video = t_c3d + sync_offset_s"],
    ),
    "camera on a non-video file": (
        lambda r: edit(r, GRASP, lambda d: d["files"][1].update(camera="c1")),
        GRASP,
        "files[1].camera",
        ["a camera is named only for video files"],
    ),
    "bad motion id": (
        _rename_walk,
        "motions/Walk 01/motion.yaml",
        "",
        [
            "expected the folder name (the motion id) to be an id of 1-64 lower-case letters",
            "found 'Walk 01'",
        ],
    ),
    "bad date": (
        lambda r: edit(r, WALK, lambda d: d.update(date="2023-02-30")),
        WALK,
        "date",
        ["expected a calendar date as YYYY-MM-DD, found '2023-02-30'"],
    ),
    "implausible height": (
        lambda r: edit(r, "subjects/s01.yaml", lambda d: d.update(height=168)),
        "subjects/s01.yaml",
        "height",
        [
            "expected a body height in metres between 0.5 and 2.5, found 168",
            "(centimetres? write 1.68)",
        ],
    ),
    "implausible mass": (
        lambda r: edit(r, "subjects/s02.yaml", lambda d: d.update(mass=8000)),
        "subjects/s02.yaml",
        "mass",
        ["expected a body mass in kilograms between 10 and 300"],
    ),
    "measurement above the height": (
        lambda r: edit(r, "subjects/s01.yaml", lambda d: d["anthropometrics"].update(thigh=1700)),
        "subjects/s01.yaml",
        "anthropometrics.thigh",
        ["expected a length in millimetres below the body height (1680 mm), found 1700"],
    ),
    "measurement in metres": (
        lambda r: edit(r, "subjects/s01.yaml", lambda d: d["anthropometrics"].update(shank=0.41)),
        "subjects/s01.yaml",
        "anthropometrics.shank",
        ["(metres? write 410)"],
    ),
    "negative measurement": (
        lambda r: edit(r, "subjects/s01.yaml", lambda d: d["anthropometrics"].update(shank=-4)),
        "subjects/s01.yaml",
        "anthropometrics.shank",
        ["> 0", "found the number -4"],
    ),
    "not a number": (
        lambda r: edit(r, "subjects/s02.yaml", lambda d: d.update(mass=float("nan"))),
        "subjects/s02.yaml",
        "mass",
        ["expected a finite number, found nan"],
    ),
    "duplicate YAML key": (
        _duplicate_key,
        "subjects/s02.yaml",
        "",
        ["expected valid YAML, found a syntax error at line 4", "found the key 'sex' twice"],
    ),
    "object mesh missing": (
        lambda r: (r / "objects/table.obj").unlink(),
        "objects/table.yaml",
        "mesh",
        ["found no file 'table.obj'"],
    ),
    "object markers on a line": (
        lambda r: edit(r, "objects/table.yaml", lambda d: d["markers"].update(t3=[2.4, 0, 0.75])),
        "objects/table.yaml",
        "markers",
        ["expected markers that span a plane"],
    ),
    "object marker position": (
        lambda r: edit(r, "objects/cup.yaml", lambda d: d["markers"].update(cup1=[0, 0.1])),
        "objects/cup.yaml",
        "markers.cup1",
        ["expected at least 3 item(s) (a position [x, y, z] in metres", "found a list of 2"],
    ),
    "duplicate subject": (
        lambda r: edit(
            r,
            WALK,
            lambda d: d["subjects"].append({"id": "s01", "marker_set": "kit", "prefix": "b:"}),
        ),
        WALK,
        "subjects[1].id",
        ["expected a unique subject, found 's01' again (first at subjects[0].id)"],
    ),
    "object marker labels clash": (
        _clash_marker_labels,
        GRASP,
        "objects[1].prefix",
        ["found 'cup1' also used by objects[0]", "give the objects distinct prefixes"],
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_problem_names_file_field_and_expectation(root: Path, case: str) -> None:
    change, relative, at, fragments = CASES[case]
    change(root)

    where = f"{root / relative}: {at + ': ' if at else ''}"
    matching = [m for m in validate_dataset(root) if m.startswith(where)]

    assert matching, f"no message starts with {where!r}: {validate_dataset(root)}"
    assert any(all(f in m for f in fragments) for m in matching), matching


def test_unknown_marker_set_is_checked_when_marker_sets_are_given(root: Path) -> None:
    edit(root, WALK, lambda d: d["subjects"][0].update(marker_set="kitt"))

    assert validate_dataset(root) == []
    assert validate_dataset(root, marker_sets=["kit", "cmu"]) == [
        f"{root / WALK}: subjects[0].marker_set: expected a known marker set, found 'kitt'; "
        "did you mean 'kit'?"
    ]


def test_problems_of_one_document_are_all_reported(root: Path) -> None:
    def break_many(doc: dict[str, Any]) -> None:
        doc.update(date=20230504, institution=["kit"])
        doc["files"][0]["kind"] = "C3D"

    edit(root, WALK, break_many)

    with pytest.raises(DatasetError) as raised:
        load_motion(root, "walk_01")
    assert [e.field for e in raised.value.errors] == ["date", "files[0].kind", "institution"]
    assert str(raised.value).startswith(f"{root / WALK}: 3 problems:\n")


# --- problems stay where they are ---------------------------------------------------------------


def test_a_broken_motion_does_not_lose_the_others(root: Path) -> None:
    (root / "motions/walk_01/motion.yaml").write_text("subjects: [s01\n")
    shutil.copytree(root / "motions/grasp_cup", root / "motions/grasp_cup_2")

    dataset = load_dataset(root)

    assert [m.id for m in dataset.motions] == ["grasp_cup", "grasp_cup_2"]
    assert [p.path for p in dataset.problems] == [str(root / WALK)]
    assert "expected valid YAML, found a syntax error at line" in dataset.problems[0].message


def test_a_motion_folder_without_motion_yaml_is_a_problem(root: Path) -> None:
    (root / "motions/empty").mkdir()

    assert validate_dataset(root) == [
        f"{root / 'motions/empty/motion.yaml'}: expected a file here, found none"
    ]


def test_an_invalid_subject_rejects_only_the_motions_that_use_it(root: Path) -> None:
    edit(root, "subjects/s02.yaml", lambda d: d.update(sex="M"))

    dataset = load_dataset(root)

    assert [m.id for m in dataset.motions] == ["walk_01"]
    assert [s.id for s in dataset.subjects] == ["s01"]
    subject_file = root / "subjects/s02.yaml"
    assert [p.message for p in dataset.problems] == [
        f"{root / GRASP}: subjects[0].id: expected a valid subject, found 1 problem(s) in "
        f"{subject_file}",
        f"{subject_file}: sex: expected one of 'female', 'male', 'other', 'unknown', found text "
        "'M'; did you mean 'male'?",
    ]
    with pytest.raises(DatasetError) as raised:
        load_motion(root, "grasp_cup")
    assert [e.path for e in raised.value.errors] == [str(root / GRASP), str(subject_file)]


def test_an_invalid_object_rejects_the_motions_that_use_it(root: Path) -> None:
    edit(root, "objects/cup.yaml", lambda d: d.update(kind="tool"))

    dataset = load_dataset(root)

    assert [m.id for m in dataset.motions] == ["walk_01"]
    assert [o.id for o in dataset.objects] == ["table"]
    assert any("objects[0].id: expected a valid object" in p.message for p in dataset.problems)


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda r: (r / "dataset.yaml").unlink(), "dataset.yaml: expected a file here, found none"),
        (
            lambda r: edit(r, "dataset.yaml", lambda d: d.update(version="1.0")),
            "dataset.yaml: version: expected a semantic version such as '1.0.0'",
        ),
        (
            lambda r: (r / "dataset.yaml").write_text(
                (r / "dataset.yaml").read_text().replace("country: DE}", "country: NO}", 1)
            ),
            "institutions[0].country: expected text (an ISO 3166-1 alpha-2 country code such as "
            "'DE' (quote 'NO')), found false (YAML reads unquoted yes/no/on/off/true/false as ",
        ),
        (
            lambda r: edit(r, "dataset.yaml", lambda d: d["projects"][0].update(institution="kti")),
            "projects[0].institution: expected a known institution (in institutions), found 'kti'; "
            "did you mean 'kit'?",
        ),
        (lambda r: shutil.rmtree(r / "motions"), "motions: expected a folder of motion folders"),
    ],
)
def test_an_unusable_dataset_is_fatal(
    root: Path, change: Callable[[Path], object], expected: str
) -> None:
    change(root)

    with pytest.raises(InputError, match=None) as raised:
        load_dataset(root)
    assert expected in str(raised.value)
    assert any(expected in message for message in validate_dataset(root))


def test_unknown_ids_given_to_the_single_loaders_get_suggestions(root: Path) -> None:
    with pytest.raises(InputError, match=r"found 'walk_1'; did you mean 'walk_01'\?"):
        load_motion(root, "walk_1")
    with pytest.raises(InputError, match=r"found 's3'; known: 's01', 's02'"):
        load_subject(root, "s3")


# --- privacy ------------------------------------------------------------------------------------


def test_private_details_never_reach_the_public_representation(root: Path) -> None:
    dataset = load_dataset(root)
    jane = dataset.subject("s01")

    assert jane.private["email"] == "jane.roe@example.org"
    public_texts = [
        json.dumps(jane.public_dict()),
        json.dumps(dataset.public_dict()),
        repr(jane),
        repr(dataset),
    ]
    for text in public_texts:
        assert "Jane" not in text and "jane.roe" not in text
        assert "private=" not in text and '"private"' not in text
    assert str(root) not in json.dumps(dataset.public_dict())  # no local paths either
    assert jane.public_dict()["anthropometrics"]["thigh_m"] == pytest.approx(0.43)


def test_messages_about_private_fields_do_not_show_their_values(root: Path) -> None:
    edit(root, "subjects/s01.yaml", lambda d: d.update(private="Jane Roe, 0170 1234567"))

    messages = validate_dataset(root)

    assert any("subjects/s01.yaml: private: expected a mapping" in m for m in messages)
    assert not any("Jane" in m or "1234567" in m for m in messages)


# --- tags ---------------------------------------------------------------------------------------


def test_tags_are_resolved_to_node_ids(root: Path) -> None:
    resolve = fake_resolver(
        {"walk": "locomotion/walk", "walking": "locomotion/walk", "grasp": "manipulation/grasp"}
    )

    dataset = load_dataset(root, resolve_tag=resolve)

    assert dataset.problems == ()
    assert dataset.motions[0].tags == ("locomotion/walk", "manipulation/grasp")
    assert load_dataset(root).motions[0].tags == ("grasp", "walking")  # no resolver: as written


def test_an_unknown_tag_rejects_its_motion_with_the_resolver_suggestion(root: Path) -> None:
    edit(root, GRASP, lambda d: d.update(tags=["grasp", "wlak"]))
    resolve = fake_resolver({"walk": "locomotion/walk", "grasp": "manipulation/grasp"})

    dataset = load_dataset(root, resolve_tag=resolve)

    assert [m.id for m in dataset.motions] == ["walk_01"]
    assert [p.message for p in dataset.problems] == [
        f"{root / GRASP}: tags[1]: unknown term 'wlak'; did you mean 'walk'?"
    ]


# --- the schemas agree with the code ------------------------------------------------------------


def _schema(name: str) -> dict[str, Any]:
    return yaml.safe_load((SCHEMA_DIR / f"{name}.yaml").read_text(encoding="utf-8"))


def test_schemas_and_dataclasses_agree() -> None:
    subject, obj, motion = _schema("subject"), _schema("object"), _schema("motion")
    file_schema = motion["$defs"]["file"]["properties"]

    assert tuple(subject["properties"]["anthropometrics"]["properties"]) == ANTHROPOMETRIC_NAMES
    assert len(ANTHROPOMETRIC_NAMES) == 25
    assert subject["properties"]["sex"]["enum"] == list(typing.get_args(Sex))
    assert obj["properties"]["kind"]["enum"] == list(typing.get_args(ObjectKind))
    assert file_schema["kind"]["enum"] == list(typing.get_args(FileKind))
    assert file_schema["visibility"]["enum"] == list(typing.get_args(Visibility))
    assert all("slug" not in _schema(n).get("$defs", {}) for n in ("subject", "object", "motion"))
