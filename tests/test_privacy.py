"""The privacy gate (motiondb.privacy): every spelling of a private value, in every kind of
output, is found and named by table, column, row and subject, never shown."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from motiondb import privacy
from motiondb.body.model import load_marker_sets
from motiondb.db.tables import TABLES, to_arrow
from motiondb.formats.c3d import read_c3d
from motiondb.formats.c3d_writer import write_c3d
from motiondb.privacy import Gate, private_values, private_values_of
from motiondb.raw.ingest import ingest_motion
from motiondb.raw.loader import load_object, load_subject
from motiondb.sample.writer import write_scale_sample
from motiondb.web.site import environment

PRIVATE = {
    "name": "Łukasz Öztürk-Élan",
    "email": "l.oz@example.org",
    "phone": "+49 721 608-4711",
    "mrn": 7340021,
    "born": "1990-05-12",  # an unquoted YAML date stays text (the dataset's loader)
    "notes": ["O'Brien & Partner"],
    "age": 34,  # too short to search for: it would match everywhere
}


@pytest.fixture(scope="module")
def gate() -> Gate:
    return Gate(private_values_of("s07", PRIVATE))


@pytest.mark.parametrize(("text", "field"), [
    ("walk of Łukasz Öztürk-Élan", "private.name"),
    ("WALK OF ŁUKASZ ÖZTÜRK-ÉLAN", "private.name"),  # Unicode case folding
    ("walk of łukasz öztürk-élan", "private.name"),
    ('{"comment": "\\u0141ukasz \\u00d6zt\\u00fcrk-\\u00c9lan"}', "private.name"),  # JSON
    ("mail L.OZ@EXAMPLE.ORG", "private.email"),
    ("call 497216084711", "private.phone"),  # digits only
    ("file 7340021", "private.mrn"),
    ("born 1990-05-12", "private.born"),
])
def test_text_spellings_are_found(gate: Gate, text: str, field: str) -> None:
    (finding,) = gate.check_text("x.html", text)
    assert finding.subject == "s07" and finding.what == f"contains subject s07's {field}"


def test_html_escaped_values_are_found(gate: Gate) -> None:
    html = environment().from_string("<p>{{ comment }}</p>").render(comment="O'Brien & Partner")
    assert "O'Brien" not in html  # escaped by the site's templates
    (finding,) = gate.check_text("site/motion/m1.html", html)
    assert finding.what == "contains subject s07's private.notes[0]"


def test_nothing_is_found_in_clean_text(gate: Gate) -> None:
    assert gate.check_text("x", "a walk at 34 years, 1.62 m, comment by Lukas") == []
    assert private_values_of("s01", {"age": 34, "flag": True, "empty": None, "id": "ab"}) == []


def test_binary_files_are_searched_in_utf8_and_latin1(gate: Gate) -> None:
    for data in ("Łukasz Öztürk-Élan".encode(), "ŁUKASZ ÖZTÜRK-ÉLAN".encode(),
                 b"\x00\x01SUBJECTS NAMES l.oz@example.org\xff"):
        (finding,) = gate.check_bytes("motions/m1/m1.c3d", data)
        assert finding.where == "motions/m1/m1.c3d"
    assert gate.check_bytes("m1.c3d", "Jürgen".encode("latin-1")) == []
    latin = Gate(private_values_of("s08", {"name": "Jürgen Weiß"}))
    assert latin.check_bytes("m1.c3d", b"JOURNAL " + "Jürgen Weiß".encode("latin-1"))


@pytest.mark.parametrize("suffix", [".urdf", ".osim", ".xml", ".json"])
def test_model_exports_are_read_as_text(gate: Gate, suffix: str) -> None:
    """Calibrated models (URDF, OpenSim, MMM XML) and documents: every letter case is found."""
    data = '<robot name="łukasz ÖZTÜRK-élan"/>'.encode()
    (finding,) = gate.check_bytes(f"calibrations/s07/day-1{suffix}", data)
    assert finding.what == "contains subject s07's private.name"
    assert gate.check_bytes("m1.c3d", data) == []  # binary: only the usual letter cases


def test_parquet_cells_are_named_by_table_column_row_and_key(gate: Gate, tmp_path: Path) -> None:
    objects = to_arrow("objects", {
        "object_id": ["cup", "bowl"], "label": ["Cup", "bowl of Łukasz Öztürk-Élan"],
        "kind": ["manipulated"] * 2, "mass_kg": [0.2, 0.3], "mesh": ["cup.obj", "bowl.obj"],
        "n_markers": pa.array([4, 7340021], pa.int32()), "description": [None, None]})
    path = tmp_path / "objects.parquet"
    pq.write_table(objects, path, compression="zstd")
    findings = sorted(str(f) for f in gate.check_file("tables/objects.parquet", path))
    assert findings == [
        "tables/objects.parquet: column label, row 1 (object_id=bowl): contains subject s07's "
        "private.name; not publishable",
        "tables/objects.parquet: column n_markers, row 1 (object_id=bowl): holds subject s07's "
        "private.mrn; not publishable",
    ]
    assert all("Łukasz" not in f for f in findings)


def test_duckdb_tables_are_searched(gate: Gate, tmp_path: Path) -> None:
    path = tmp_path / "index.duckdb"
    with duckdb.connect(str(path)) as con:
        con.execute("CREATE TABLE tree_nodes (node_id TEXT, label TEXT)")
        con.execute("INSERT INTO tree_nodes VALUES ('walk', 'walk'), ('x', 'l.oz@example.org')")
    (finding,) = gate.check_file("index/motiondb.duckdb", path)
    assert str(finding).startswith("index/motiondb.duckdb: tree_nodes: column label, row 1: "
                                   "contains subject s07's private.email")


def test_withheld_bytes_are_found_whatever_the_name(tmp_path: Path) -> None:
    raw_video = b"\x00\x00\x00\x18ftypmp42" + bytes(range(256)) * 40
    gate = Gate((), privacy.withheld_of({"withheld": [
        {"path": "raw/motions/m1/cam.mp4", "sha256": hashlib.sha256(raw_video).hexdigest()}]}))
    copy = tmp_path / "innocent.bin"
    copy.write_bytes(raw_video)
    (finding,) = gate.check_file("site/files/innocent.bin", copy)
    assert finding.what == "is a copy of the withheld file raw/motions/m1/cam.mp4"
    assert gate.check_bytes("other.bin", raw_video + b"x") == []


def test_unchanged_clean_files_are_not_read_again(gate: Gate, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """With a state file, a rerun reads only the table files that changed, and a changed
    file, gate or visibility is checked again."""
    folder = tmp_path / "tables"
    (folder / "markers").mkdir(parents=True)
    motions = pa.table({"motion_id": ["m1", "m2"], "data_visibility": ["public", "public"]})
    pq.write_table(motions, folder / "motions.parquet")
    for part, motion in (("b0", "m1"), ("b1", "m2")):
        pq.write_table(pa.table({"motion_id": [motion], "note": ["clean"]}),
                       folder / "markers" / f"{part}.parquet")
    paths = privacy.table_files(folder, sorted(folder.rglob("*.parquet")))
    read: list[str] = []
    inspect_file = Gate.inspect_file

    def counted(self: Gate, where: str, path: Path) -> tuple[list, str]:
        read.append(where)
        return inspect_file(self, where, path)

    monkeypatch.setattr(Gate, "inspect_file", counted)
    state = tmp_path / "privacy.state.json"
    assert privacy.check_tables(gate, paths, state=state) == [] and len(read) == 3
    read.clear()
    assert privacy.check_tables(gate, paths, state=state) == [] and read == []
    part = folder / "markers" / "b0.parquet"
    content, before = part.read_bytes(), part.stat().st_mtime_ns
    part.unlink()
    part.write_bytes(content)  # written again (a batch's part after a tag edit): same bytes
    os.utime(part, ns=(before + 10**9, before + 10**9))
    assert privacy.check_tables(gate, paths, state=state) == [] and read == []
    part.write_bytes(content.replace(b"clean", b"CLEAN"))  # same size, other bytes
    os.utime(part, ns=(before + 2 * 10**9, before + 2 * 10**9))
    assert privacy.check_tables(gate, paths, state=state) == []
    assert read == ["tables/markers/b0.parquet"]
    read.clear()
    pq.write_table(pa.table({"motion_id": ["m2"], "note": ["walk of Łukasz Öztürk-Élan"]}),
                   folder / "markers" / "b1.parquet")
    (finding,) = privacy.check_tables(gate, paths, state=state)
    assert read == ["tables/markers/b1.parquet"] and "private.name" in str(finding)
    read.clear()
    assert len(privacy.check_tables(gate, paths, state=state)) == 1  # findings never kept
    assert read == ["tables/markers/b1.parquet"]
    pq.write_table(pa.table({"motion_id": ["m2"], "note": ["clean"]}),
                   folder / "markers" / "b1.parquet")
    pq.write_table(motions.set_column(1, "data_visibility", [["public", "internal"]]),
                   folder / "motions.parquet")
    read.clear()
    (hidden,) = privacy.check_tables(gate, paths, state=state)  # visibility changed: all again
    assert len(read) == 3 and "m2" in str(hidden)
    read.clear()
    other = Gate(private_values_of("s08", {"name": "Jürgen Weiß"}))
    privacy.check_tables(other, paths, state=state)
    assert len(read) == 3  # another gate checks everything


def test_visibility_of_sources_is_enforced() -> None:
    motions = pa.table({"motion_id": ["m1", "m2"], "data_visibility": ["public", "internal"]})
    markers = pa.table({"motion_id": ["m1", "m2", "m2"]})
    files = pa.table({"path": ["raw/motions/m1/a.c3d", "raw/motions/m2/b.c3d"],
                      "visibility": ["public", "protected"]})
    findings = [str(f) for f in privacy.visibility_findings(
        {"motions": motions, "markers": markers, "files": files})]
    assert findings == [
        "tables/files.parquet: raw/motions/m2/b.c3d: lists a protected file; not publishable",
        "tables/markers.parquet: motion_id=m2: holds frame data of a motion whose capture data "
        "are not public; not publishable",
    ]
    assert set(privacy.FRAME_DATA) >= {"markers", "joint_angles", "com", "sensor_frames"}
    assert not set(privacy.FRAME_DATA) & {"motions", "files", "videos", "subjects"}
    assert set(privacy.FRAME_DATA) | set(privacy.MOTION_METADATA) == {
        n for n, t in TABLES.items() if "motion_id" in {c.name for c in t.columns}}


def test_private_values_are_read_as_written(tmp_path: Path) -> None:
    (tmp_path / "subjects").mkdir()
    (tmp_path / "subjects" / "s01.yaml").write_text(
        "sex: female\nheight: 1.6\nmass: 50\nprivate:\n  born: 1990-05-12\n  ids: [123456, 'x']\n"
        "  name: Zoë\n")
    (tmp_path / "subjects" / "s02.yaml").write_text("height: 175\nprivate: {name: Bad File}\n")
    found = {(v.subject, v.field) for v in private_values(tmp_path / "subjects")}
    assert found == {("s01", "private.born"), ("s01", "private.ids[0]"), ("s01", "private.name"),
                     ("s02", "private.name")}  # an invalid subject file's values stay private


def test_a_public_c3d_naming_a_subject_fails_its_motion(tmp_path: Path) -> None:
    write_scale_sample(tmp_path, 1, seconds=0.3)
    motion = tmp_path / "motions" / "walk_00000"
    path = motion / "walk_00000.c3d"
    recording = read_c3d(path)
    email = yaml.safe_load((tmp_path / "subjects" / "s01.yaml").read_text())["private"]["email"]
    write_c3d(path, rate_hz=recording.rate_hz, labels=list(recording.labels),
              points_m=recording.markers, events=[(f"contact {email}", "General", 0.1)])
    result = ingest_motion(
        tmp_path, "walk_00000",
        marker_sets={n: s.labels for n, s in load_marker_sets().items()},
        object_model=lambda o: load_object(tmp_path, o),
        subject=lambda s: load_subject(tmp_path, s))
    assert result.manifest.status == "failed" and result.manifest.subjects == ()
    assert result.manifest.error == ("privacy gate: motions/walk_00000/walk_00000.c3d: contains "
                                     "subject s01's private.email; not publishable")
    assert {w["path"] for w in result.manifest.withheld} == {
        "raw/motions/walk_00000/walk_00000_cam1.mp4"}
    assert np.all([t.num_rows == 0 for t in result.tables.values()])


def test_frame_data_of_hidden_motions_found_in_any_row_group(tmp_path: Path) -> None:
    """A part is read a row group at a time: a hidden motion in its last group is found, once,
    though it spans two groups."""
    folder = tmp_path / "tables"
    (folder / "com").mkdir(parents=True)
    pq.write_table(pa.table({"motion_id": ["m1", "m2"], "data_visibility": ["public", "internal"]}),
                   folder / "motions.parquet")
    part = folder / "com" / "b0.parquet"
    with pq.ParquetWriter(part, pa.schema([("motion_id", pa.string())])) as writer:
        for ids in (["m1"] * 3, ["m1", "m2"], ["m2"] * 2):
            writer.write_table(pa.table({"motion_id": ids}))
    assert pq.ParquetFile(part).num_row_groups == 3
    paths = privacy.table_files(folder, [folder / "motions.parquet", part])
    (finding,) = privacy.check_tables(Gate([]), paths)
    assert str(finding).startswith("tables/com/b0.parquet: motion_id=m2: holds frame data")
