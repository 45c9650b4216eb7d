"""Release archives: reproducible bytes, checksums, metadata validated by frictionless and
mlcroissant, DuckDB views, privacy, verification and safe extraction."""

from __future__ import annotations

import calendar
import gzip
import hashlib
import io
import json
import re
import tarfile
import xml.etree.ElementTree as ET
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

import duckdb
import frictionless
import mlcroissant as mlc
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml
from conftest import snakemake

from motiondb import cli
from motiondb.db.tables import TABLES, to_arrow, write_table
from motiondb.errors import InputError
from motiondb.layout import PARTITIONED, Layout
from motiondb.privacy import PrivacyError, load_gate
from motiondb.release.archive import (
    MB,
    archive_bound,
    build_release,
    bytes_member,
    check_private,
    manifest,
    motion_groups,
    pack_parts,
    plan_release,
    release_date,
    write_archive,
)
from motiondb.release.verify import safe_extract, verify_path, verify_tree

RELEASE_DATE = "2021-06-01"


def test_release_date_is_the_day_of_publication() -> None:
    assert release_date("2020-02-29") == "2020-02-29"
    assert release_date(None, {"SOURCE_DATE_EPOCH": "1700000000"}) == "2023-11-14"
    assert release_date(None, {}) == datetime.now(UTC).date().isoformat()
    with pytest.raises(InputError, match="YYYY-MM-DD"):
        release_date("29.02.2020")


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def cap_mb(workflow_results: Path) -> float:
    """A part size cap that splits the sample's data into several parts: 1.5 × its largest
    motion.xml."""
    largest = max(p.stat().st_size for p in workflow_results.glob("motions/*/motion.xml"))
    return round(1.5 * largest / MB, 1)


@pytest.fixture(scope="module")
def release_dir(
    workflow_results: Path, cap_mb: float, tmp_path_factory: pytest.TempPathFactory
) -> Path:
    """A release of the sample, data parts capped at ``cap_mb``."""
    out = tmp_path_factory.mktemp("release") / "a"
    build_release(workflow_results, workflow_results / "sample", out, part_max_mb=cap_mb,
                  date=RELEASE_DATE)
    return out


@pytest.fixture(scope="module")
def unpacked(release_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every archive unpacked by the standard library's tarfile (filter 'data') into one tree."""
    dest = tmp_path_factory.mktemp("unpacked")
    for archive in sorted(release_dir.glob("*.tar.gz")):
        with tarfile.open(archive) as tar:
            tar.extractall(dest, filter="data")
    (root,) = dest.iterdir()
    return root


def _index(release_dir: Path) -> dict:
    return json.loads((release_dir / "release.json").read_text())


def test_same_inputs_give_identical_bytes(
    release_dir: Path, workflow_results: Path, cap_mb: float, tmp_path: Path
) -> None:
    again = tmp_path / "b"
    code = cli.main(["release", "--results", str(workflow_results), "--out", str(again),
                     "--part-max-mb", str(cap_mb), "--date", RELEASE_DATE])
    assert code == 0
    first = sorted(p.name for p in release_dir.iterdir())
    assert first == sorted(p.name for p in again.iterdir())
    assert len(first) >= 4  # metadata, at least two data parts, the indexes
    for name in first:
        assert (release_dir / name).read_bytes() == (again / name).read_bytes(), name


def test_index_checksums_and_parts(
    release_dir: Path, workflow_results: Path, cap_mb: float
) -> None:
    index = _index(release_dir)
    dataset = yaml.safe_load((workflow_results / "sample" / "dataset.yaml").read_text())
    motions = pq.read_table(workflow_results / "tables" / "motions.parquet").to_pandas()
    assert (index["name"], index["version"], index["license"]) == (
        dataset["name"], dataset["version"], dataset["license"])
    assert index["date"] == RELEASE_DATE
    sums = dict(reversed(line.split("  ")) for line in
                (release_dir / "SHA256SUMS").read_text().splitlines())
    archives = {a["file"]: a for a in index["archives"]}
    assert set(sums) == set(archives) == {p.name for p in release_dir.glob("*.tar.gz")}
    for name, entry in archives.items():
        path = release_dir / name
        assert sums[name] == entry["sha256"] == _sha(path)
        assert entry["bytes"] == path.stat().st_size
    kinds = [a["kind"] for a in index["archives"]]
    assert kinds[0] == "metadata" and set(kinds[1:]) == {"data"} and len(kinds) >= 3
    data = [a for a in index["archives"] if a["kind"] == "data"]
    assert [a["part"] for a in data] == list(range(1, len(data) + 1))
    assert all(a["bytes"] <= cap_mb * MB for a in data)
    assert index["part_max_mb"] == cap_mb
    shipped = [m for a in data for m in a["motions"]]
    assert sorted(set(shipped)) == sorted(motions.motion_id[motions.status == "ok"])
    assert shipped == sorted(shipped)  # parts in motion order; a split motion spans neighbours


def test_archive_entries_are_normalised(release_dir: Path, unpacked: Path) -> None:
    index = _index(release_dir)
    year, month, day = map(int, index["date"].split("-"))
    epoch = calendar.timegm((year, month, day, 0, 0, 0))
    for archive in sorted(release_dir.glob("*.tar.gz")):
        header = archive.read_bytes()[:10]
        assert header[:2] == b"\x1f\x8b" and header[3] & 0x08 == 0  # gzip, no file name
        assert header[4:8] == b"\0\0\0\0"  # gzip mtime 0
        with tarfile.open(archive) as tar:
            members = tar.getmembers()
        names = [m.name for m in members]
        assert names == sorted(names)
        assert all(m.name.startswith(f"{index['root']}/") for m in members)
        assert {(m.type, m.mtime, m.uid, m.gid, m.uname, m.gname, m.mode) for m in members} == {
            (tarfile.REGTYPE, epoch, 0, 0, "", "", 0o644)}
    assert unpacked.name == index["root"]


def test_manifests_and_layout(unpacked: Path, workflow_results: Path, release_dir: Path) -> None:
    manifests = sorted((unpacked / "manifests").glob("*.json"))
    assert len(manifests) == len(_index(release_dir)["archives"])
    listed = set()
    for path in manifests:
        for entry in json.loads(path.read_text())["files"]:
            file = unpacked / entry["path"]
            assert file.stat().st_size == entry["bytes"] and _sha(file) == entry["sha256"]
            listed.add(entry["path"])
    everything = {p.relative_to(unpacked).as_posix() for p in unpacked.rglob("*") if p.is_file()}
    assert everything - listed == {f"manifests/{p.name}" for p in manifests}
    for name in ("README.md", "LICENSE", "CITATION.cff", "datapackage.json", "croissant.json",
                 "views.sql", "taxonomy/motion_description_tree.yaml"):
        assert (unpacked / name).is_file(), name
    produced = {p.name for p in (workflow_results / "tables").iterdir()}
    assert {p.name for p in (unpacked / "tables").iterdir()} == produced & {
        Layout(workflow_results).table(n).name for n in TABLES}
    for name in PARTITIONED:  # every part, byte for byte
        parts = Layout(workflow_results).table_files(name)
        assert parts and [p.name for p in sorted((unpacked / "tables" / name).iterdir())] == [
            p.name for p in parts]
        assert all(_sha(unpacked / "tables" / name / p.name) == _sha(p) for p in parts)
    for xml in sorted((workflow_results / "motions").glob("*/motion.xml")):
        shipped = unpacked / "motions" / xml.parent.name / "motion.xml"
        assert shipped.read_bytes() == xml.read_bytes()
    files = pq.read_table(workflow_results / "tables" / "files.parquet").to_pandas()
    raw = files[files.path.str.startswith("raw/")]
    for row in raw.itertuples():
        videos = unpacked / "motions" / row.motion_id / "video"
        expected = row.visibility == "public" and not (row.kind == "video" and videos.is_dir())
        assert (unpacked / row.path).is_file() == expected, row.path
        if expected:
            assert _sha(unpacked / row.path) == row.sha256
    assert not list(unpacked.glob("raw/subjects/*")) and not list(unpacked.rglob("motion.yaml"))
    videos = Layout(workflow_results).table("videos")
    published = pq.read_table(videos).to_pandas() if videos.exists() else pd.DataFrame()
    for row in published[published.path.notna()].itertuples() if len(published) else ():
        assert row.visibility == "public"
        assert _sha(unpacked / row.path) == row.sha256 == _sha(workflow_results / row.path)
    assert not list(unpacked.rglob("internal"))


def _strings(path: Path) -> list[str]:
    """Text inside a file, read the way its format stores it."""
    if path.suffix == ".parquet":
        table = pq.read_table(path)
        found = [str(v) for column in table.itercolumns() for v in column.to_pylist()]
        metadata = table.schema.metadata or {}
        return found + [b.decode() for kv in metadata.items() for b in kv]
    if path.suffix == ".xml":
        found = []
        for element in ET.parse(path).iter():
            found += [element.tag, element.text or "", element.tail or ""]
            found += [f"{k}={v}" for k, v in element.attrib.items()]
        return found
    return [path.read_bytes().decode("latin-1")]


def test_no_private_subject_values_anywhere(unpacked: Path, workflow_results: Path) -> None:
    private = []
    for path in sorted((workflow_results / "sample" / "subjects").glob("*.yaml")):
        private += [str(v) for v in yaml.safe_load(path.read_text())["private"].values()]
    assert {"Alice Example", "bob@example.org"} <= set(private)
    files = sorted(p for p in unpacked.rglob("*") if p.is_file())
    assert {p.suffix for p in files} >= {".parquet", ".xml", ".c3d", ".mp4", ".json", ".md"}
    for path in files:
        text = "\n".join(_strings(path)).lower()
        for value in private:
            assert value.lower() not in text, (path, value)
    planted = unpacked.parent / "planted.parquet"
    pq.write_table(pa.table({"comment": ["walk of Alice Example"]}), planted,
                   compression="zstd")
    assert any("alice example" in s.lower() for s in _strings(planted))


def test_release_gate_finds_private_values(workflow_results: Path) -> None:
    raw = workflow_results / "sample"
    gate = load_gate(raw / "subjects")
    assert {(v.subject, v.field) for v in gate.values} >= {("s01", "private.name"),
                                                            ("s02", "private.email")}
    sink = pa.BufferOutputStream()
    comments = [f"walk {i} by CAROL EXAMPLE" for i in range(500)]
    pq.write_table(pa.table({"motion_id": [f"m{i}" for i in range(500)], "comment": comments}),
                   sink, compression="zstd", write_statistics=False)
    data = sink.getvalue().to_pybytes()
    assert b"carol" not in data.lower()  # compressed: only a column scan finds it
    path = workflow_results / "gate-test.parquet"
    path.write_bytes(data)
    try:
        (hit, *_) = gate.check_file("tables/motions.parquet", path)
    finally:
        path.unlink()
    assert hit.subject == "s03" and "column comment, row 0" in hit.where
    assert "private.name" in str(hit) and "carol" not in str(hit).lower()
    (text,) = gate.check_bytes("README.md", b"contact BOB@example.org")
    assert text.subject == "s02" and "private.email" in str(text)
    assert gate.check_bytes("README.md", b"nothing here") == []
    release = plan_release(workflow_results, raw, part_max_mb=2000, date=RELEASE_DATE)
    check_private(release, gate)  # the sample's release is clean
    leaky = replace(release, archives=(replace(release.archives[0], members=(
        *release.archives[0].members, bytes_member("NOTES.md", "Alice Example was here"))),))
    with pytest.raises(PrivacyError, match=r"metadata.tar.gz: NOTES.md: contains subject s01's "
                                           r"private.name"):
        check_private(leaky, gate)


def _published_tables(unpacked: Path) -> set[str]:
    """Names of the tables below the release's tables/: files and folders of parts."""
    return {p.stem for p in (unpacked / "tables").iterdir()}


def test_datapackage_validates_with_frictionless(unpacked: Path, workflow_results: Path) -> None:
    descriptor = unpacked / "datapackage.json"
    assert frictionless.Package.validate_descriptor(str(descriptor)).valid
    package = frictionless.Package(str(descriptor))
    document = json.loads(descriptor.read_text())
    dataset = yaml.safe_load((workflow_results / "sample" / "dataset.yaml").read_text())
    assert document["version"] == dataset["version"]
    assert document["licenses"][0]["name"] == dataset["license"]
    subjects = next(r for r in document["resources"] if r["name"] == "subjects")
    units = {f["name"]: f.get("unit") for f in subjects["schema"]["fields"]}
    assert units == {"subject_id": None, "sex": None, "age_years": "year", "height_m": "m",
                     "mass_kg": "kg"}
    names = {r.name for r in package.resources}
    assert names == _published_tables(unpacked)
    parted = next(r for r in document["resources"] if r["name"] == "markers")
    assert parted["path"] == [f"tables/markers/{p.name}" for p in
                              sorted((unpacked / "tables" / "markers").iterdir())]
    assert parted["bytes"] == sum(p.stat().st_size for p in (unpacked / "tables" /
                                                             "markers").iterdir())
    # frictionless reads Parquet through pyarrow, so it cannot count bytes or hash them
    # (motiondb verify and the manifests check those); its row checks run on small tables
    checklist = frictionless.Checklist(skip_errors=["byte-count", "hash-count"])
    checked = 0
    for resource in package.resources:
        table = TABLES[resource.name]
        fields = {f.name: f for f in resource.schema.fields}
        assert list(fields) == [c.name for c in table.columns]
        assert fields[table.columns[0].name].description == table.columns[0].description
        if resource.multipart:  # frictionless reads one Parquet file per resource
            continue
        if pq.read_metadata(unpacked / resource.path).num_rows <= 500:
            report = resource.validate(checklist)
            assert report.valid, report.flatten(["type", "note"])
            checked += 1
    assert checked >= 8
    broken = json.loads(descriptor.read_text())
    subjects = next(r for r in broken["resources"] if r["name"] == "subjects")
    subjects["schema"]["fields"][0]["type"] = "integer"  # subject ids are text
    resource = frictionless.Package(broken, basepath=str(unpacked)).get_resource("subjects")
    assert not resource.validate(checklist).valid


def test_croissant_validates_with_mlcroissant(unpacked: Path) -> None:
    path = unpacked / "croissant.json"
    dataset = mlc.Dataset(jsonld=str(path))
    issues = dataset.metadata.ctx.issues
    assert not issues.errors and not issues.warnings
    records = list(dataset.records("subjects"))
    expected = pq.read_table(unpacked / "tables" / "subjects.parquet").to_pylist()
    assert [r["subjects/subject_id"].decode() for r in records] == [
        e["subject_id"] for e in expected]
    assert [r["subjects/height_m"] for r in records] == [e["height_m"] for e in expected]
    document = json.loads(path.read_text())
    assert {r["@id"] for r in document["recordSet"]} == _published_tables(unpacked)
    com = list(dataset.records("com"))  # a partitioned table: a FileSet of every part
    parts = sorted((unpacked / "tables" / "com").glob("*.parquet"))
    assert len(parts) > 1 and len(com) == pq.read_table(unpacked / "tables" / "com").num_rows
    unlicensed = {k: v for k, v in document.items() if k != "license"}
    assert any("license" in w for w in mlc.Dataset(jsonld=unlicensed).metadata.ctx.issues.warnings)
    subjects = next(r for r in document["recordSet"] if r["@id"] == "subjects")
    subjects["field"][0]["source"]["fileObject"]["@id"] = "tables/none.parquet"
    with pytest.raises(mlc.ValidationError, match=r"none\.parquet"):
        mlc.Dataset(jsonld=document)


def test_views_sql_recreates_duckdb_views(unpacked: Path, monkeypatch) -> None:
    monkeypatch.chdir(unpacked)
    con = duckdb.connect()
    con.execute((unpacked / "views.sql").read_text())
    views = {r[0] for r in con.execute(
        "SELECT view_name FROM duckdb_views() WHERE NOT internal").fetchall()}
    assert views == _published_tables(unpacked)
    for path in sorted((unpacked / "tables").iterdir()):
        (count,) = con.execute(f'SELECT count(*) FROM "{path.stem}"').fetchone()
        assert count == pq.read_table(path).num_rows, path.stem
    comment = con.execute("SELECT comment FROM duckdb_columns() WHERE table_name = 'subjects' "
                          "AND column_name = 'height_m'").fetchone()[0]
    assert comment == "body height, m"
    heights = con.execute("SELECT subject_id, height_m FROM subjects ORDER BY 1").fetchall()
    assert dict(heights)["s02"] == pytest.approx(1.78)


def test_verify_release_and_tampering(release_dir: Path, unpacked: Path, tmp_path: Path,
                                      capsys) -> None:
    assert cli.main(["verify", str(release_dir)]) == 0
    assert "verified" in capsys.readouterr().out
    assert verify_tree(unpacked).ok
    metadata = next(release_dir.glob("*-metadata.tar.gz"))
    extracted = tmp_path / "x"
    assert cli.main(["verify", str(metadata), "--extract", str(extracted)]) == 0
    assert (extracted / _index(release_dir)["root"] / "views.sql").is_file()

    copy = tmp_path / metadata.name
    data = bytearray(metadata.read_bytes())
    data[len(data) // 2] ^= 0xFF
    copy.write_bytes(bytes(data))
    (tmp_path / "SHA256SUMS").write_bytes((release_dir / "SHA256SUMS").read_bytes())
    report = verify_path(copy)
    assert not report.ok and "SHA-256 differs from SHA256SUMS" in report.problems[0]
    assert cli.main(["verify", str(copy)]) == 1

    tree = tmp_path / "tree"
    for archive in sorted(release_dir.glob("*.tar.gz")):
        safe_extract(archive, tree)
    root = tree / _index(release_dir)["root"]
    assert verify_tree(root).ok
    subjects = root / "tables" / "subjects.parquet"
    pq.write_table(pq.read_table(subjects).drop_columns(["mass_kg"]), subjects)
    (root / "motiondb.duckdb").write_bytes(b"a user's own file")
    next(root.glob("motions/*/motion.xml")).unlink()
    report = verify_tree(root)
    problems = "\n".join(report.problems)
    assert re.search(r"subjects\.parquet: (SHA-256 differs|\d+ bytes, metadata\.json says)",
                     problems)
    assert "subjects.parquet: schema differs" in problems
    assert "motion.xml: listed in" in problems and "missing" in problems
    assert any("motiondb.duckdb: in no manifest" in w for w in report.warnings)


def _tar(path: Path, *members: tuple[tarfile.TarInfo, bytes | None]) -> Path:
    with tarfile.open(path, "w:gz") as tar:
        for info, data in members:
            if data is not None:
                info.size = len(data)
            tar.addfile(info, io.BytesIO(data) if data is not None else None)
    return path


def _info(name: str, kind: bytes = tarfile.REGTYPE, link: str = "") -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.type, info.linkname = kind, link
    return info


@pytest.mark.parametrize(
    ("members", "problem"),
    [
        ([(_info("/etc/evil"), b"x")], "absolute path"),
        ([(_info("r/../../evil"), b"x")], "'..'"),
        ([(_info("r/link", tarfile.SYMTYPE, "../../evil"), None)], "points outside"),
        ([(_info("r/link", tarfile.SYMTYPE, "/etc/passwd"), None)], "absolute path"),
        ([(_info("r/hard", tarfile.LNKTYPE, "../evil"), None)], "points outside"),
        ([(_info("r/hard", tarfile.LNKTYPE, "r/none"), None)], "no earlier regular file"),
        ([(_info("r/tty", tarfile.CHRTYPE), None)], "character device"),
        ([(_info("r/disk", tarfile.BLKTYPE), None)], "block device"),
        ([(_info("r/pipe", tarfile.FIFOTYPE), None)], "FIFO"),
        ([(_info("r/a"), b"1"), (_info("r/a"), b"2")], "appears twice"),
    ],
)
def test_safe_extract_refuses(tmp_path: Path, members, problem: str) -> None:
    archive = _tar(tmp_path / "bad.tar.gz", (_info("r/ok.txt"), b"fine"), *members)
    dest = tmp_path / "out" / "dest"
    with pytest.raises(InputError, match=problem) as caught:
        safe_extract(archive, dest)
    assert "bad.tar.gz" in str(caught.value)
    assert not dest.exists() and not (tmp_path / "evil").exists()
    report = verify_path(archive)
    assert not report.ok and problem in report.problems[0]


def test_safe_extract_checks_links_on_disk(tmp_path: Path) -> None:
    # p -> q/.. looks inside lexically, but q -> . makes it the parent of the folder
    archive = _tar(tmp_path / "sly.tar.gz",
                   (_info("q", tarfile.SYMTYPE, "."), None),
                   (_info("p", tarfile.SYMTYPE, "q/.."), None))
    with pytest.raises(InputError, match="outside"):
        safe_extract(archive, tmp_path / "dest")
    assert not (tmp_path / "dest" / "p").exists()
    good = _tar(tmp_path / "good.tar.gz",
                (_info("r/a.txt"), b"payload"),
                (_info("r/b.txt", tarfile.LNKTYPE, "r/a.txt"), None),
                (_info("r/c.txt", tarfile.SYMTYPE, "a.txt"), None))
    assert safe_extract(good, tmp_path / "fine") == ["r/a.txt"]
    assert (tmp_path / "fine" / "r" / "b.txt").read_bytes() == b"payload"
    assert (tmp_path / "fine" / "r" / "c.txt").read_bytes() == b"payload"
    with pytest.raises(InputError, match="exists already"):
        safe_extract(good, tmp_path / "fine")


def test_archive_size_bound_and_packing(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    members = [bytes_member(f"motions/m{i}/noise.bin", rng.bytes(n))
               for i, n in enumerate((1, 511, 513, 200_000, 1_300_000))]
    members.append(bytes_member("motions/m9/zeros.bin", b"\0" * 2_000_000))
    path = tmp_path / "x.tar.gz"
    listed = bytes_member("manifests/x.json", manifest(path.name, members))
    write_archive(path, "root", [*members, listed], 0)
    actual = path.stat().st_size
    bound = archive_bound([*(m.bytes for m in members), listed.bytes])
    assert actual <= bound
    noise = sum(m.bytes for m in members[:5])
    assert actual > noise  # random bytes do not compress: the bound is nearly tight
    with gzip.open(path) as handle:
        assert len(handle.read()) % 10240 == 0

    groups = [(f"m{i}", [bytes_member(f"motions/m{i}/{j}", b"\0" * size)
                         for j, size in enumerate(sizes)])
              for i, sizes in enumerate([(400_000,), (300_000, 300_000), (900_000, 900_000),
                                         (50_000,)])]
    cap = 1_000_000
    parts = pack_parts(groups, cap)
    assert [[(m, e.path.rsplit("/", 1)[1]) for m, e in p] for p in parts] == [
        [("m0", "0")], [("m1", "0"), ("m1", "1")], [("m2", "0")], [("m2", "1"), ("m3", "0")]]
    for part in parts:
        paths = [e.path for _, e in part]
        allowance = 256 + sum(len(p) + 160 for p in paths)
        assert archive_bound([*(e.bytes for _, e in part), allowance]) <= cap
    big = [("m0", [bytes_member("motions/m0/huge.c3d", b"\0" * (cap + 1))])]
    with pytest.raises(InputError, match=r"huge\.c3d.*release\.part_max_mb"):
        pack_parts(big, cap)


def test_snakemake_release_target(workflow_results: Path, release_dir: Path) -> None:
    run = snakemake("release", "--cores", "1", "--config", f"results={workflow_results}")
    assert run.returncode == 0, run.stderr[-3000:]
    built = workflow_results / "release"
    index = _index(built)
    assert index["part_max_mb"] == 2000 and len(index["archives"]) == 2  # one data part
    ours = _index(release_dir)
    assert index["archives"][1]["motions"] == sorted({m for a in ours["archives"]
                                                      for m in a["motions"]})
    assert verify_path(built).ok
    dry = snakemake("release", "--dry-run", "--config", f"results={workflow_results}")
    assert dry.returncode == 0 and "Nothing to be done" in dry.stdout + dry.stderr


def _write_rows(results: Path, name: str, rows: list[dict]) -> None:
    columns = {f.name: [row.get(f.name) for row in rows] for f in TABLES[name].schema}
    write_table(str(results / "tables" / f"{name}.parquet"), to_arrow(name, columns))


def test_anonymised_videos_replace_public_raw_videos(tmp_path: Path) -> None:
    raw, results = tmp_path / "raw", tmp_path / "results"
    listed = {"m1": [("m1.c3d", "c3d", "public"), ("m1_cam1.mp4", "video", "public"),
                     ("m1_cam2.mp4", "video", "internal"), ("cams/side.avi", "video", "public"),
                     ("cams/top.mp4", "video", "public")],
              "m2": [("m2.c3d", "c3d", "public"), ("m2_cam1.mp4", "video", "public"),
                     ("m2_notes.txt", "other", "protected")],
              "m3": [("m3.c3d", "c3d", "public")]}
    rows = []
    for motion, files in listed.items():
        for name, kind, visibility in files:
            path = raw / "motions" / motion / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(f"{motion}/{name}".encode())
            rows.append({"motion_id": motion, "path": f"raw/motions/{motion}/{name}",
                         "kind": kind, "bytes": path.stat().st_size, "sha256": _sha(path),
                         "visibility": visibility})
        (results / "motions" / motion).mkdir(parents=True)
        if motion != "m3":
            (results / "motions" / motion / "motion.xml").write_text("<MMM/>")
    (results / "tables").mkdir()
    _write_rows(results, "files", rows)
    _write_rows(results, "motions", [{"motion_id": m, "status": "failed" if m == "m3" else "ok",
                                      "data_visibility": "public"} for m in listed])
    videos = results / "motions" / "m1" / "video"
    videos.mkdir()
    for name in ("m1_cam1.mp4", "m1_cam2.mp4", "cams_side.mp4"):  # top.mp4 failed: none
        (videos / name).write_bytes(b"blurred " + name.encode())
    groups = {m: [e.path for e in members] for m, members in motion_groups(results, raw)}
    assert groups == {
        "m1": ["motions/m1/motion.xml", "motions/m1/video/cams_side.mp4",
               "motions/m1/video/m1_cam1.mp4", "raw/motions/m1/m1.c3d"],
        "m2": ["motions/m2/motion.xml", "raw/motions/m2/m2.c3d", "raw/motions/m2/m2_cam1.mp4"],
    }
    (raw / "motions" / "m2" / "m2.c3d").write_bytes(b"edited")
    with pytest.raises(InputError, match=r"m2\.c3d: changed since the files table"):
        motion_groups(results, raw)
