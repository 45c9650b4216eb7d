"""The static website built by the workflow from the bundled sample: escaping, privacy, links,
the in-browser query evaluator against motiondb.db.search, player data, plots, incremental
rebuilds."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from motiondb.body.kinematics import build, segment_poses
from motiondb.body.model import load_model, scale
from motiondb.db import index, tables
from motiondb.db.search import motion_ids
from motiondb.layout import TABLES, Layout
from motiondb.privacy import load_gate
from motiondb.recon.calibration import subject_model
from motiondb.resources import PROJECT_ROOT
from motiondb.taxonomy import load_tree
from motiondb.web.examples import run_sql_examples
from motiondb.web.player import player_payload
from motiondb.web.plots import Series, line_chart
from motiondb.web.records import load_catalog, motion_records
from motiondb.web.site import build_site

QUERIES = (
    "walk", "walk AND slow", "run OR (walk AND NOT slow)", "NOT locomotion/bipedal",
    "speed/medium", "modalities/speed/medium OR fast", "/motion/manipulation",
    '"go upstairs" OR balance', "has:force AND has:imu", "object:any", "object:Cup",
    "height>=1.8", "mass<60 OR age:40..", "sex:female AND NOT walk", "duration:5",
    "duration<=4.5 AND subjects:1", "error<0.0007", "error>=0.001", "subjects>1",
    "institution:motiondb-lab AND project:\"Synthetic sample\"", "NOT (walk OR run)",
)


@pytest.fixture(scope="module")
def site(workflow_results: Path) -> Path:
    folder = workflow_results / "site"
    assert (folder / "index.html").is_file()
    return folder


class _Page(HTMLParser):
    """Collects links and checks that every opened element is closed in order."""

    VOID = frozenset({"meta", "link", "br", "img", "input", "hr", "source", "wbr", "col", "path",
                      "rect", "line"})

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[str] = []
        self.links: list[str] = []
        self.problems: list[str] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        for name, value in attrs:
            if name in ("href", "src") and value is not None:
                self.links.append(value)
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag: str, attrs: list) -> None:
        for name, value in attrs:
            if name in ("href", "src") and value is not None:
                self.links.append(value)

    def handle_endtag(self, tag: str) -> None:
        if tag in self.VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.problems.append(f"</{tag}> closes <{self.stack[-1] if self.stack else None}>")
            return
        self.stack.pop()


def _pages(site: Path) -> list[Path]:
    return sorted(site.rglob("*.html"))


def test_pages_parse_and_links_stay_inside(site: Path) -> None:
    pages = _pages(site)
    assert len(pages) > 30
    for page in pages:
        parser = _Page()
        parser.feed(page.read_text(encoding="utf-8"))
        assert not parser.problems, (page, parser.problems[:3])
        assert parser.stack == [], (page, parser.stack)
        for link in parser.links:
            parts = urlsplit(link)
            assert not parts.scheme and not parts.netloc, f"{page}: external link {link}"
            if not parts.path:
                continue
            target = (page.parent / unquote(parts.path)).resolve()
            if target.is_relative_to(site.resolve()):
                assert target.exists(), f"{page}: broken link {link}"


def test_no_request_can_leave_the_site(site: Path) -> None:
    for path in [*site.rglob("*.html"), *site.rglob("*.css"), *(site / "static").rglob("*.js")]:
        text = path.read_text(encoding="utf-8")
        text = text.replace('xmlns="http://www.w3.org/2000/svg"', "")
        assert not re.search(r"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}", text, re.I), path


def test_user_strings_are_escaped(site: Path) -> None:
    page = (site / "motion" / "walk_slow.html").read_text(encoding="utf-8")
    assert "&lt;script&gt;alert(&#39;not escaped&#39;)&lt;/script&gt;" in page
    assert "<script>alert" not in page
    index = (site / "data" / "index.js").read_text(encoding="utf-8")
    assert "<script>" not in index and "\\u003cscript>alert" in index


def test_private_fields_never_appear(site: Path, workflow_results: Path) -> None:
    secrets = []
    for path in sorted((workflow_results / "sample" / "subjects").glob("*.yaml")):
        private = yaml.safe_load(path.read_text())["private"]
        secrets += [str(v) for v in private.values()]
    assert "Alice Example" in secrets
    for path in site.rglob("*"):
        if path.is_file() and path.suffix in (".html", ".js", ".css"):
            text = path.read_text(encoding="utf-8")
            assert not [s for s in secrets if s in text], path


def test_only_public_files_are_listed(workflow_results: Path, tmp_path: Path) -> None:
    folder = tmp_path / "tables"
    shutil.copytree(workflow_results / "tables", folder)
    files = pq.read_table(folder / "files.parquet").to_pylist()
    hidden = next(f for f in files if f["motion_id"] == "walk_slow" and f["kind"] == "c3d")
    hidden["visibility"] = "protected"
    columns = {name: [row[name] for row in files] for name in files[0]}
    tables.write_table(str(folder / "files.parquet"), tables.to_arrow("files", columns))
    with index.connect(workflow_results / "index" / "motiondb.duckdb") as con:
        errors = index.fit_errors(con)
    records = motion_records(load_catalog(folder, optional=("videos",)), load_tree(), errors)
    walk = next(r for r in records if r["motion_id"] == "walk_slow")
    listed = [f["path"] for f in walk["files"]]
    assert hidden["path"] not in listed
    # recorded videos only as their anonymised web version
    raw_videos = [f["path"] for f in files
                  if f["motion_id"] == "walk_slow" and f["kind"] == "video"]
    assert raw_videos and not set(raw_videos) & set(listed)
    assert "derived/motions/walk_slow/video/walk_slow_cam1.mp4" in listed
    assert len(walk["files"]) == sum(
        f["motion_id"] == "walk_slow" and f["visibility"] == "public" for f in files)


def test_downloads_match_the_files_and_videos_tables(site: Path, workflow_results: Path) -> None:
    files = pq.read_table(workflow_results / "tables" / "files.parquet").to_pylist()
    videos = pq.read_table(Layout(workflow_results).table("videos")).to_pylist()
    page = (site / "motion" / "walk_slow.html").read_text(encoding="utf-8")
    rows = [f for f in files if f["motion_id"] == "walk_slow" and f["kind"] != "video"]
    rows += [{"path": f"derived/{v['path']}", "bytes": v["bytes"], "sha256": v["sha256"]}
             for v in videos if v["motion_id"] == "walk_slow"]
    for row in rows:
        copy = site / "files" / row["path"]
        assert copy.stat().st_size == row["bytes"]
        assert row["sha256"] in page and f'href="../files/{row["path"]}"' in page
    assert not list((site / "files" / "raw").rglob("*.mp4"))  # no unblurred video published


def _browser_results(site: Path, queries: tuple[str, ...]) -> list:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: cannot run the site's query.js outside a browser")
    script = (
        "global.window = {};"
        f"require({json.dumps(str(site / 'data' / 'index.js'))});"
        f"require({json.dumps(str(site / 'static' / 'query.js'))});"
        "const out = JSON.parse(process.argv[1]).map(q => {"
        " try { return window.MotionQuery.run(q, window.MOTIONDB_INDEX); }"
        " catch (e) { return 'error: ' + e.message; } });"
        "console.log(JSON.stringify(out));"
    )
    run = subprocess.run([node, "-e", script, json.dumps(queries)], capture_output=True,
                         text=True, check=True)
    return json.loads(run.stdout)


def test_browser_queries_match_motiondb_search(site: Path, workflow_results: Path) -> None:
    with index.connect(workflow_results / "index" / "motiondb.duckdb") as con:
        tree = index.index_tree(con)
        expected = [motion_ids(con, q, tree) for q in QUERIES]
    assert _browser_results(site, QUERIES) == expected
    assert all(expected) and len({tuple(e) for e in expected}) > 10  # varied, non-empty
    bad = _browser_results(site, ("walk run", "medium", "height>tall", "(walk", "nosuchtag"))
    assert all(isinstance(b, str) and b.startswith("error: ") for b in bad), bad
    assert "ambiguous" in bad[1]


def test_player_skeleton_matches_ground_truth(site: Path, workflow_results: Path) -> None:
    text = (site / "data" / "motion" / "walk_slow.js").read_text(encoding="utf-8")
    payload = json.loads(text.removeprefix("window.MOTIONDB_MOTION = ").rstrip(";\n"))
    assert payload["rate_hz"] == 25.0 and payload["frames"] == 125
    (subject,) = payload["subjects"]
    names = subject["segments"]
    xyz = np.array(subject["xyz_mm"], dtype=float).reshape(payload["frames"], len(names), 3)
    truth = pq.read_table(
        workflow_results / "sample" / "ground_truth" / "walk_slow" / "joint_angles.parquet"
    ).to_pandas()
    kin = build(scale(load_model(), 1.62, 55.0))
    errors = []
    for frame in (0, 60, 124):
        row = truth[truth.frame == frame * 4].iloc[0]
        q = np.zeros(kin.model.nq)
        for i, name in enumerate(kin.coordinate_names):
            if name in row.index:
                q[i] = row[name]
        q[:6] = [row.root_x, row.root_y, row.root_z, row.root_yaw, row.root_pitch, row.root_roll]
        poses = segment_poses(kin, q)
        expected = np.array([poses[n].translation for n in names]) * 1000
        errors.append(np.linalg.norm(xyz[frame] - expected, axis=1).max())
    assert max(errors) < 20.0, errors  # mm: reconstruction error plus rounding
    markers = pq.read_table(
        workflow_results / "motions" / "walk_slow" / "markers.parquet").to_pandas()
    frame8 = markers[markers.frame == 8].dropna()
    assert len(frame8) == 53
    labels = payload["markers"]["labels"]
    grid = np.array(payload["markers"]["xyz_mm"], dtype=float).reshape(
        payload["frames"], len(labels), 3)
    for row in frame8.itertuples():
        got = grid[2, labels.index(f"{row.entity_id}:{row.marker}")]
        assert np.allclose(got, [row.x_m * 1000, row.y_m * 1000, row.z_m * 1000], atol=0.51)


def test_player_uses_the_calibrated_model(workflow_results: Path, tmp_path: Path) -> None:
    motion_dir = tmp_path / "walk_slow"
    shutil.copytree(workflow_results / "motions" / "walk_slow", motion_dir)
    motion = next(r for r in pq.read_table(workflow_results / "tables" / "motions.parquet")
                  .to_pylist() if r["motion_id"] == "walk_slow")
    sizes = {"s01": (1.62, 55.0)}

    def shank_mm(payload: dict) -> float:
        (subject,) = payload["subjects"]
        names = subject["segments"]
        xyz = np.array(subject["xyz_mm"], dtype=float).reshape(payload["frames"], len(names), 3)
        return float(np.linalg.norm(xyz[0, names.index("l_hindfoot")]
                                    - xyz[0, names.index("l_shank")]))

    plain = shank_mm(player_payload(motion_dir, motion, sizes, {}, []))
    table = tables.to_arrow("subject_calibration", {
        "motion_id": ["walk_slow"], "subject_id": ["s01"], "quantity": ["segment_scale"],
        "name": ["shank"], "value": [1.1]})
    tables.write_table(str(motion_dir / "subject_calibration.parquet"), table)
    calibrated = shank_mm(player_payload(motion_dir, motion, sizes, {}, []))
    expected = np.linalg.norm(subject_model(1.62, 55.0, table, "s01").segment("l_hindfoot")
                              .origin) * 1000
    assert calibrated == pytest.approx(expected, abs=1.0)  # integer mm
    assert calibrated == pytest.approx(1.1 * plain, abs=1.5)


def test_sql_examples_against_numpy(workflow_results: Path) -> None:
    with index.connect(workflow_results / "index" / "motiondb.duckdb") as con:
        results = {r["example"].title: r for r in run_sql_examples(con)}
    assert all(r["error"] is None for r in results.values())
    slow = results["Walking motions slower than 1 m/s"]
    rows = {(r[0], r[1]): float(r[2]) for r in slow["rows"]}
    root = pq.read_table(Layout(workflow_results).table("root_poses")).to_pandas()
    walk = root[(root.motion_id == "walk_slow")].dropna().sort_values("frame")
    speed = np.hypot(walk.x_m.iloc[-1] - walk.x_m.iloc[0], walk.y_m.iloc[-1] - walk.y_m.iloc[0])
    speed /= walk.time_s.iloc[-1] - walk.time_s.iloc[0]
    assert rows[("walk_slow", "s01")] == pytest.approx(speed, abs=5e-4)
    assert ("run_forward", "s03") not in rows
    knees = results["Mean knee flexion by subject height"]
    angles = pq.read_table(Layout(workflow_results).table("joint_angles")).to_pandas()
    s01 = angles[(angles.subject_id == "s01") & angles.joint.isin(["LKx", "RKx"])].angle_rad
    row = next(r for r in knees["rows"] if r[0] == "s01")
    assert float(row[3]) == pytest.approx(np.degrees(s01.dropna().mean()), abs=0.01)


def test_line_chart_is_deterministic_and_maps_data() -> None:
    x = np.linspace(0.0, 2.0, 5)
    y = np.array([0.0, 1.0, np.nan, 3.0, 4.0])
    svg = line_chart(x, [Series("a<b", y)], title="T & t", x_label="time (s)", y_label="m")
    assert svg == line_chart(x, [Series("a<b", y)], title="T & t", x_label="time (s)",
                             y_label="m")
    root = ET.fromstring(svg)
    ns = {"s": "http://www.w3.org/2000/svg"}
    (path,) = root.findall("s:path", ns)
    moves = re.findall(r"([ML])([\d.]+) ([\d.]+)", path.get("d"))
    assert [m[0] for m in moves] == ["M", "L", "M", "L"]  # the NaN breaks the line
    xs = [float(m[1]) for m in moves]
    assert xs[1] - xs[0] == pytest.approx(xs[3] - xs[2], abs=0.11)  # equal x steps
    ys = [float(m[2]) for m in moves]
    assert ys[0] > ys[1] > ys[2] > ys[3]  # larger values are higher up
    assert "a&lt;b" in svg and "T &amp; t" in svg


def test_rebuild_rewrites_only_the_changed_motion(workflow_results: Path,
                                                  tmp_path: Path) -> None:
    results = tmp_path / "results"
    results.mkdir()
    for name in ("tables", "motions", "index"):
        shutil.copytree(workflow_results / name, results / name)
    raw = workflow_results / "sample"
    out = tmp_path / "site"
    db = results / "index" / "motiondb.duckdb"
    shutil.copytree(workflow_results / "site", out, copy_function=shutil.copy2)
    first = build_site(results, out, index=db, gate=load_gate(raw / "subjects"))
    # same inputs, same bytes: rebuilding over the workflow's site changes nothing
    assert first.written == () and first.removed == () and first.failed == ()
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}

    motions = pq.read_table(results / "tables" / "motions.parquet").to_pylist()
    for row in motions:
        if row["motion_id"] == "walk_fast":
            row["comment"] = "Brisk walk, re-annotated."
    columns = {name: [row[name] for row in motions] for name in motions[0]}
    tables.write_table(str(results / "tables" / "motions.parquet"),
                       tables.to_arrow("motions", columns))
    index.build_index({n: Layout(results).table(n) for n in TABLES}, load_tree(), db)
    second = build_site(results, out, index=db, gate=load_gate(raw / "subjects"))
    changed = sorted(p.relative_to(out).as_posix() for p, t in before.items()
                     if p.stat().st_mtime_ns != t)
    assert changed == sorted(second.written)
    assert set(changed) == {"motion/walk_fast.html", "data/index.js"}
    # its player data are not made again: a comment or tag edit keeps them (no pinocchio)
    assert (out / "data/motion/walk_fast.js").is_file()
    assert "data/motion/walk_fast.js" not in {*second.written, *second.unchanged}
    assert "re-annotated" in (out / "motion" / "walk_fast.html").read_text(encoding="utf-8")


def test_three_js_is_vendored_from_the_lock_file(site: Path) -> None:
    lock = json.loads((PROJECT_ROOT / "site" / "package-lock.json").read_text())
    version = lock["packages"]["node_modules/three"]["version"]
    vendored = (site / "vendor" / "three.min.js").read_bytes()
    assert vendored == (PROJECT_ROOT / "site" / "node_modules" / "three" / "build"
                        / "three.min.js").read_bytes()
    assert f'"{version.split(".")[1]}"'.encode() in vendored  # three's REVISION string


def test_long_lists_are_split_into_linked_pages(workflow_results: Path, tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("motiondb.web.site.PAGE_SIZE", 4)
    out = tmp_path / "site"
    build_site(workflow_results, out, index=workflow_results / "index" / "motiondb.duckdb",
               gate=load_gate(workflow_results / "sample" / "subjects"), player=False,
               tag_queries=False)
    motions = pq.read_table(workflow_results / "tables" / "motions.parquet").to_pylist()
    tags = pq.read_table(workflow_results / "tables" / "motion_tags.parquet").to_pylist()
    tree = load_tree()
    walks = sorted({t["motion_id"] for t in tags
                    if "walk" in (t["node_id"], *tree.ancestors(t["node_id"]))})
    performers = pq.read_table(workflow_results / "tables" / "motion_subjects.parquet")
    subject = sorted({r["motion_id"] for r in performers.to_pylist() if r["subject_id"] == "s01"})
    for stem, expected in (("motions", sorted(m["motion_id"] for m in motions)),
                           ("tag/walk", walks), ("subject/s01", subject)):
        pages = -(-len(expected) // 4)
        assert pages >= 2, stem
        listed = []
        for number in range(1, pages + 1):
            path = out / (f"{stem}.html" if number == 1 else f"{stem}.{number}.html")
            html = path.read_text(encoding="utf-8")
            table = html.split('<table class="motions">', 1)[1].split("</table>", 1)[0]
            listed += re.findall(r'href="(?:\.\./)?motion/([^"]+)\.html"', table)
            links = re.findall(r'<nav class="pages">(.*?)</nav>', html, re.S)[0]
            assert f"<b>{number}</b>" in links and links.count("<a href") == pages - 1, path
        assert sorted(listed) == expected and len(listed) == len(expected), stem
        assert not (out / f"{stem}.{pages + 1}.html").exists()
