"""The DuckDB index: tables, views, tree closure, macros, facets, read-only sharing, atomicity."""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import duckdb
import pyarrow.parquet as pq
import pytest
import yaml

from motiondb.db import index, tables
from motiondb.db.search import motion_ids, search
from motiondb.errors import InputError
from motiondb.taxonomy import DEFAULT_TREE_PATH, load_tree

NAN = math.nan


def _fit(motion_id: str, subject_id: str, error: float) -> dict:
    """A fit_summary row of a fit on the height-scaled model (all its frames held out)."""
    return {"motion_id": motion_id, "subject_id": subject_id, "mean_error_m": error,
            "calibration": "none", "held_out_mean_error_m": error}


DATA = {
    "institutions": [{"institution_id": "lab-a", "name": "Lab A", "country": "DE"}],
    "projects": [{"project_id": "p1", "name": "Walking Study", "institution_id": "lab-a"}],
    "subjects": [
        {"subject_id": "f1", "sex": "female", "age_years": 24.0, "height_m": 1.62, "mass_kg": 55.0},
        {"subject_id": "m1", "sex": "male", "age_years": 40.0, "height_m": 1.85, "mass_kg": 90.0},
        {"subject_id": "u1", "sex": "unknown", "age_years": NAN, "height_m": 1.70, "mass_kg": 70.0},
    ],
    "objects": [
        {"object_id": "cup", "label": "cup", "kind": "manipulated"},
        {"object_id": "tbl", "label": "table", "kind": "environment"},
    ],
    "motions": [
        {
            "motion_id": "m_walk",
            "status": "ok",
            "duration_s": 5.0,
            "has_video": True,
            "has_force": False,
            "has_imu": False,
            "n_subjects": 1,
            "institution_id": "lab-a",
            "project_id": "p1",
        },
        {
            "motion_id": "m_run",
            "status": "ok",
            "duration_s": 12.0,
            "has_video": False,
            "has_force": True,
            "has_imu": False,
            "n_subjects": 1,
            "institution_id": "lab-a",
        },
        {
            "motion_id": "m_pour",
            "status": "ok",
            "duration_s": 8.0,
            "has_video": True,
            "has_force": False,
            "has_imu": True,
            "n_subjects": 1,
            "project_id": "p1",
        },
        {"motion_id": "m_pair", "status": "ok", "duration_s": 3.0, "n_subjects": 2},
        {"motion_id": "m_failed", "status": "failed", "error": "bad.c3d: truncated"},
    ],
    "motion_subjects": [
        {"motion_id": m, "subject_id": s}
        for m, s in (
            ("m_walk", "f1"),
            ("m_run", "m1"),
            ("m_pour", "u1"),
            ("m_pair", "f1"),
            ("m_pair", "m1"),
        )
    ],
    "motion_objects": [
        {"motion_id": "m_pour", "object_id": "cup"},
        {"motion_id": "m_pour", "object_id": "tbl"},
    ],
    "motion_tags": [
        {"motion_id": m, "node_id": n}
        for m, n in (
            ("m_walk", "walk"),
            ("m_walk", "slow"),
            ("m_run", "run"),
            ("m_run", "fast"),
            ("m_pour", "pour"),
            ("m_pour", "right-handed"),
            ("m_pair", "walk"),
            ("m_pair", "forward"),
        )
    ],
    "fit_summary": [
        _fit("m_walk", "f1", 0.001),
        _fit("m_run", "m1", 0.02),
        _fit("m_pour", "u1", NAN),
        _fit("m_pair", "f1", 0.002),
        _fit("m_pair", "m1", 0.05),
    ],
    "markers": [
        {
            "motion_id": "m_walk",
            "entity_id": "f1",
            "frame": f,
            "time_s": f / 100,
            "marker": "LASI",
            "x_m": 0.1 * f,
            "y_m": 0.0,
            "z_m": 1.0,
        }
        for f in range(3)
    ],
}
ALL = {"m_failed", "m_pair", "m_pour", "m_run", "m_walk"}


def write_tables(folder: Path, data: dict[str, list[dict]] = DATA) -> dict[str, Path]:
    """Parquet files with the published schemas; columns not given are null."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, rows in data.items():
        schema = tables.TABLES[name].schema
        columns = {f.name: [row.get(f.name) for row in rows] for f in schema}
        paths[name] = folder / f"{name}.parquet"
        tables.write_table(str(paths[name]), tables.to_arrow(name, columns))
    return paths


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("results")
    paths = write_tables(root / "tables")
    out = root / "index" / "motiondb.duckdb"
    index.build_index(paths, load_tree(), out)
    return out


@pytest.fixture()
def con(built: Path):
    with index.connect(built) as connection:
        yield connection


def test_tables_copied_and_per_frame_tables_viewed(built: Path, con, monkeypatch) -> None:
    views = {
        r[0]
        for r in con.execute("SELECT view_name FROM duckdb_views() WHERE NOT internal").fetchall()
    }
    assert views == {"markers"}
    monkeypatch.chdir("/")  # the view's relative path resolves against the index's folder
    assert con.execute("SELECT frame, x_m FROM markers ORDER BY frame").fetchall() == [
        (0, 0.0),
        (1, 0.1),
        (2, 0.2),
    ]
    for name in DATA:
        parquet = pq.read_table(built.parent.parent / "tables" / f"{name}.parquet")
        rows = con.sql(f"SELECT * FROM {name}").to_arrow_table()
        assert rows.schema.names == parquet.schema.names
        assert sorted(map(repr, rows.to_pylist())) == sorted(map(repr, parquet.to_pylist()))
    comment = con.execute(
        "SELECT comment FROM duckdb_columns() WHERE table_name = 'subjects' "
        "AND column_name = 'height_m'"
    ).fetchone()[0]
    assert comment == "body height, m"


def test_tree_closure_matches_parent_walk(con) -> None:
    nodes = yaml.safe_load(DEFAULT_TREE_PATH.read_text(encoding="utf-8"))["nodes"]
    parent = {n["id"]: n["parent"] for n in nodes}
    expected = set()
    for node in parent:
        current, depth = node, 0
        while current is not None:
            expected.add((current, node, depth))
            current, depth = parent[current], depth + 1
    rows = con.execute("SELECT ancestor, descendant, depth FROM tree_closure").fetchall()
    assert len(rows) == len(expected) and set(rows) == expected
    ranges = con.execute(
        "SELECT a.node_id, list(d.node_id ORDER BY d.node_id) FROM tree_nodes a "
        "JOIN tree_nodes d ON d.node_key BETWEEN a.node_key AND a.last_key GROUP BY a.node_id"
    ).fetchall()
    below = {}
    for ancestor, descendant, _ in expected:
        below.setdefault(ancestor, []).append(descendant)
    assert {a: sorted(d) for a, d in ranges} == {a: sorted(d) for a, d in below.items()}


def test_macros(con) -> None:
    under = con.execute("SELECT * FROM motions_under('motion/locomotion/bipedal')").fetchall()
    assert under == [("m_pair",), ("m_run",), ("m_walk",)]
    assert con.execute("SELECT * FROM motions_under('walk')").fetchall() == [
        ("m_pair",),
        ("m_walk",),
    ]
    assert con.execute("SELECT count(*) FROM subtree('modalities/speed')").fetchone()[0] == 4


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("locomotion/bipedal", {"m_pair", "m_run", "m_walk"}),
        ("sex:female", {"m_walk", "m_pair"}),
        ("sex:FEMALE AND NOT walk", set()),
        ("age:20..30", {"m_walk", "m_pair"}),
        ("NOT age:20..", {"m_pour", "m_failed"}),  # u1's age is unknown: never matches
        ("height>=1.8", {"m_run", "m_pair"}),
        ("mass<70", {"m_walk", "m_pair"}),
        ("mass<=70 AND NOT mass<70", {"m_pour"}),
        ("subjects>=2", {"m_pair"}),
        ("object:cup OR object:table", {"m_pour"}),
        ("object:tbl", {"m_pour"}),
        ("NOT object:any", ALL - {"m_pour"}),
        ("has:video", {"m_walk", "m_pour"}),
        ("has:force OR has:imu", {"m_run", "m_pour"}),
        ("institution:LAB-A", {"m_walk", "m_run"}),
        ('institution:"lab a"', {"m_walk", "m_run"}),
        ('project:"walking study" OR project:p1', {"m_walk", "m_pour"}),
        ("duration>5", {"m_run", "m_pour"}),
        ("duration:3..5", {"m_walk", "m_pair"}),
        ("error<0.03", {"m_walk", "m_run"}),  # m_pair's worst subject is 0.05 m; m_pour NaN
        ("error>0.01", {"m_run", "m_pair"}),
        ("NOT error<0.03", {"m_pair", "m_pour", "m_failed"}),
        ("walk AND sex:female AND sex:male", {"m_pair"}),
        ("NOT (walk OR run OR pour)", {"m_failed"}),
    ],
)
def test_facets_and_tags(con, text: str, expected: set[str]) -> None:
    assert motion_ids(con, text, index.index_tree(con)) == sorted(expected)


def test_search_returns_motion_rows_with_tags(built: Path) -> None:
    frame = search(built, "walk AND NOT slow")
    assert frame["motion_id"].tolist() == ["m_pair"]
    assert frame["n_subjects"].tolist() == [2]
    assert list(frame["tags"][0]) == [
        "modalities/direction/forward",
        "motion/locomotion/bipedal/walk",
    ]


def test_opens_read_only_in_two_processes_at_once(built: Path, tmp_path: Path) -> None:
    script = textwrap.dedent("""
        import sys, time
        from pathlib import Path
        from motiondb.db import index
        from motiondb.db.search import motion_ids
        con = index.connect(sys.argv[1])
        Path(sys.argv[2]).touch()
        deadline = time.monotonic() + 60
        while not Path(sys.argv[3]).exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        print(",".join(motion_ids(con, "locomotion/bipedal AND NOT run", index.index_tree(con))))
    """)
    a, b = tmp_path / "a", tmp_path / "b"
    runs = [
        subprocess.Popen(
            [sys.executable, "-c", script, str(built), str(mine), str(other)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for mine, other in ((a, b), (b, a))
    ]
    outputs = [run.communicate(timeout=120) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], outputs
    assert [out.strip() for out, _ in outputs] == ["m_pair,m_walk"] * 2
    with pytest.raises(duckdb.Error):
        index.connect(built).execute("CREATE TABLE t (x INTEGER)")


def test_failed_build_keeps_the_previous_index(built: Path, tmp_path: Path) -> None:
    data = dict(
        DATA, motion_tags=[*DATA["motion_tags"], {"motion_id": "m_run", "node_id": "sprnt"}]
    )
    paths = write_tables(tmp_path, data)
    out = tmp_path / "index" / "motiondb.duckdb"
    index.build_index(write_tables(tmp_path / "good"), load_tree(), out)
    before = index.contents(out)
    with pytest.raises(InputError, match=r"motion_tags\.parquet.*\['sprnt'\]"):
        index.build_index(paths, load_tree(), out)
    assert index.contents(out) == before
    assert sorted(p.name for p in out.parent.iterdir()) == ["motiondb.duckdb"]
    with pytest.raises(InputError, match="without the tables"):
        index.build_index({"motions": paths["motions"]}, load_tree(), out)
    with pytest.raises(InputError, match="not a MotionDB index"):
        duckdb.connect(str(tmp_path / "other.duckdb")).close()
        index.connect(tmp_path / "other.duckdb")


# --- views from anywhere, builds killed or concurrent with readers, contents ---------------------

MARKER_ROWS = [(0, 0.0), (1, 0.1), (2, 0.2)]


def _markers(con: duckdb.DuckDBPyConnection) -> list[tuple]:
    return con.execute("SELECT frame, x_m FROM markers ORDER BY frame").fetchall()


def test_views_read_their_files_from_any_directory(tmp_path: Path, monkeypatch) -> None:
    """From a working directory whose ../tables/ holds other files, in a cursor on another
    thread, in a moved and a copied results folder, and plainly with file_search_path."""
    results = tmp_path / "results"
    out = results / "index" / "motiondb.duckdb"
    index.build_index(write_tables(results / "tables"), load_tree(), out)
    write_tables(tmp_path / "other" / "tables", {"markers": DATA["markers"][:1]})
    (tmp_path / "other" / "index").mkdir()
    monkeypatch.chdir(tmp_path / "other" / "index")  # DuckDB looks here first: ../tables/...
    with index.connect(out) as con:
        assert _markers(con) == MARKER_ROWS
        monkeypatch.chdir("/")
        with ThreadPoolExecutor(1) as pool:
            assert pool.submit(lambda: _markers(con.cursor())).result() == MARKER_ROWS
    moved, copied = tmp_path / "moved", tmp_path / "copied"
    shutil.move(results, moved)
    with index.connect(moved / "index" / "motiondb.duckdb") as con:
        assert _markers(con) == MARKER_ROWS
    shutil.copytree(moved, copied)
    (moved / "tables" / "markers.parquet").unlink()  # the copy reads its own files
    with index.connect(copied / "index" / "motiondb.duckdb") as con:
        assert _markers(con) == MARKER_ROWS
    plain = (
        "import duckdb, sys; con = duckdb.connect(sys.argv[1], read_only=True); "
        "con.execute('SET file_search_path = ?', [sys.argv[2]]); "
        "print(con.execute('SELECT count(*) FROM markers').fetchone()[0])"
    )
    folder = copied / "index"
    run = subprocess.run(
        [sys.executable, "-c", plain, str(folder / "motiondb.duckdb"), str(folder)],
        cwd="/",
        capture_output=True,
        text=True,
        check=True,
    )
    assert run.stdout.strip() == "3"


HOLDER = """
import os, sys, time, duckdb
con = duckdb.connect(os.path.join(sys.argv[1], f".motiondb.duckdb.{os.getpid()}.tmp"))
con.execute("CREATE TABLE t AS SELECT range AS x FROM range(100000)")  # in the WAL
print("ready", flush=True)
time.sleep(600)
"""


def _holder(folder: Path) -> subprocess.Popen:
    """A process writing a DuckDB file named as a build's temporary file, as a build does."""
    process = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(folder)], stdout=subprocess.PIPE, text=True
    )
    assert process.stdout.readline().strip() == "ready"
    return process


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_build_removes_the_files_of_killed_builds_only(tmp_path: Path) -> None:
    out = tmp_path / "index" / "motiondb.duckdb"
    out.parent.mkdir()
    killed, alive = _holder(out.parent), _holder(out.parent)
    killed.kill()
    killed.wait()

    def files(pid: int) -> list[str]:
        return [f".motiondb.duckdb.{pid}.tmp", f".motiondb.duckdb.{pid}.tmp.wal"]

    assert _names(out.parent) == sorted(files(killed.pid) + files(alive.pid))
    reused = out.parent / f".motiondb.duckdb.{os.getppid()}.tmp"  # a running process's id
    reused.write_bytes(b"not locked by anyone")
    os.utime(reused, (1, 1))
    (out.parent / ".other.duckdb.1.tmp").touch()
    try:
        index.build_index(write_tables(tmp_path / "tables"), load_tree(), out)
        assert _names(out.parent) == sorted(
            [".other.duckdb.1.tmp", "motiondb.duckdb", *files(alive.pid)]
        )
    finally:
        alive.kill()
        alive.wait()
    recent = out.parent / f".motiondb.duckdb.{os.getppid()}.tmp"  # a build about to lock it
    recent.touch()
    assert index.remove_leftovers(out, time.time() - 60) == [
        out.parent / files(alive.pid)[0],
        out.parent / files(alive.pid)[1],
    ]
    assert recent.exists()
    assert index.remove_leftovers(out, time.time() + 60) == [recent]
    with index.connect(out) as con:
        assert motion_ids(con, "walk", index.index_tree(con)) == ["m_pair", "m_walk"]


READER = """
import sys
from pathlib import Path
from motiondb.db import index
from motiondb.db.search import motion_ids
db, log, stop = sys.argv[1:]
with open(log, "a") as out:
    while not Path(stop).exists():
        try:
            with index.connect(db) as con:
                walks = ",".join(motion_ids(con, "walk", index.index_tree(con)))
                frames = con.execute("SELECT count(*) FROM markers").fetchone()[0]
            print(f"{walks} {frames}", file=out, flush=True)
        except Exception as exc:
            print(f"error {exc!r}", file=out, flush=True)
"""


BUILDER = """
import json, sys
from motiondb.db.index import build_index
from motiondb.taxonomy import load_tree
build_index(json.loads(sys.argv[1]), load_tree(), sys.argv[2])
"""


def _killed_build(tables: dict[str, Path], out: Path) -> Path:
    """Build in another process, killed (SIGKILL) while it writes; its temporary file."""
    paths = json.dumps({name: str(path) for name, path in tables.items()})
    build = subprocess.Popen([sys.executable, "-c", BUILDER, paths, str(out)])
    partial = out.parent / f".{out.name}.{build.pid}.tmp"
    deadline = time.monotonic() + 120
    while not partial.exists():
        assert build.poll() is None, "the build ended before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.002)
    build.kill()
    build.wait()
    return partial


def _reads(log: Path, after: int, count: int) -> list[str]:
    """The reader's lines after the first ``after``, once there are ``count`` of them."""
    deadline = time.monotonic() + 120
    while len(lines := log.read_text().splitlines()[after:]) < count:
        assert time.monotonic() < deadline, "the reader stopped reading"
        time.sleep(0.02)
    return lines


def test_readers_see_the_old_or_the_new_index_during_rebuilds(tmp_path: Path) -> None:
    """A process querying in a loop while the index is rebuilt, old and new in turn, once by a
    build killed halfway: every read is one of the two versions, each rebuild is seen, the
    killed one changes nothing and the next build removes what it left."""
    data = copy.deepcopy(DATA)  # the new index: m_run is a walk too, and a frame more
    data["motion_tags"].append({"motion_id": "m_run", "node_id": "walk"})
    data["markers"].append(dict(DATA["markers"][-1], frame=3, time_s=0.03))
    versions = {
        "old": (write_tables(tmp_path / "old"), "m_pair,m_walk 3"),
        "new": (write_tables(tmp_path / "new", data), "m_pair,m_run,m_walk 4"),
    }
    out = tmp_path / "index" / "motiondb.duckdb"
    index.build_index(versions["old"][0], load_tree(), out)
    log, stop = tmp_path / "reads.log", tmp_path / "stop"
    log.touch()
    reader = subprocess.Popen(
        [sys.executable, "-c", READER, str(out), str(log), str(stop)], cwd="/"
    )
    try:
        for version in ["new", "old", "killed", "new", "old", "new"]:
            before = len(log.read_text().splitlines())
            if version == "killed":
                partial = _killed_build(versions["new"][0], out)
                assert partial.exists()
                assert set(_reads(log, len(log.read_text().splitlines()), 5)) == {
                    versions["old"][1]
                }
                continue
            tables, expected = versions[version]
            index.build_index(tables, load_tree(), out)
            deadline = time.monotonic() + 120
            while expected not in log.read_text().splitlines()[before:]:
                assert time.monotonic() < deadline, f"the reader never saw the {version} index"
                time.sleep(0.02)
    finally:
        stop.touch()
        assert reader.wait(timeout=120) == 0
    reads = log.read_text().splitlines()
    assert set(reads) == {expected for _, expected in versions.values()}, set(reads)
    assert _names(out.parent) == ["motiondb.duckdb"]


def test_contents_compare_what_readers_see(built: Path, tmp_path: Path) -> None:
    """Equal for two builds of the same tables (their files' bytes differ), different exactly
    where the data differs; also for in-memory annotation databases."""
    again = tmp_path / "again" / "index" / "motiondb.duckdb"
    index.build_index(write_tables(tmp_path / "again" / "tables"), load_tree(), again)
    assert index.contents(again) == index.contents(built)
    assert index.digest(again) == index.digest(built)
    assert again.stat().st_size == built.stat().st_size
    data = copy.deepcopy(DATA)
    data["subjects"][0]["height_m"] = 1.63
    data["markers"][0]["x_m"] = 9.0
    changed = tmp_path / "changed" / "index" / "motiondb.duckdb"
    index.build_index(write_tables(tmp_path / "changed" / "tables", data), load_tree(), changed)
    reference, other = index.contents(built), index.contents(changed)
    assert reference.keys() == other.keys() and "macro subtree" in reference
    differ = {key for key in reference if reference[key] != other[key]}
    assert differ == {"table subjects", "table search_subjects", "view markers"}
    assert index.digest(changed) != index.digest(built)
    tree = load_tree()
    pairs = [("a", "walk"), ("b", "run")]
    with (
        index.annotations_database(tree, pairs) as one,
        index.annotations_database(tree, pairs) as two,
        index.annotations_database(tree, pairs[:1]) as three,
    ):
        assert index.digest(one) == index.digest(two) != index.digest(three)
