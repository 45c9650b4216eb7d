"""The incremental site build: a rebuild makes only the files whose inputs changed, and its
output is byte for byte that of a cold build (synthetic tables of the site benchmark)."""

from __future__ import annotations

import re
import shutil
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from conftest import project_files

from bench.site import _index, write_synthetic
from motiondb.db import tables
from motiondb.db.index import connect, fit_errors, index_tree
from motiondb.jobs.batches import MotionRun
from motiondb.layout import SITE_STAGES, Layout
from motiondb.privacy import Gate, private_values_of
from motiondb.resources import SITE_DIR
from motiondb.web import site
from motiondb.web.examples import SQL_EXAMPLES, read_tables
from motiondb.web.records import load_catalog, motion_records
from motiondb.web.site import BuildReport, build_site, environment, one_down, state_path

MOTIONS = 121
PAGE = 10


@pytest.fixture(autouse=True)
def _project_files_held() -> Iterator[None]:
    """A build is keyed by the reference model among others: no other test may edit it between
    two builds of a test (the edit test of test_workflow holds the lock exclusively)."""
    with project_files():
        yield


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synthetic")
    write_synthetic(root, MOTIONS)
    _index(root, root / "index" / "motiondb.duckdb")
    return root


@pytest.fixture
def results(synthetic: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of the synthetic results, built once, with lists of PAGE motions a page."""
    monkeypatch.setattr("motiondb.web.site.PAGE_SIZE", PAGE)
    root = tmp_path / "results"
    shutil.copytree(synthetic, root, symlinks=True)
    _build(root)
    return root


def _build(root: Path, out: Path | None = None, **options: object) -> BuildReport:
    options = {"gate": Gate([]), **options}
    return build_site(root, out or root / "site", index=root / "index" / "motiondb.duckdb",
                      **options)


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _made(report: BuildReport) -> set[str]:
    return {*report.written, *report.unchanged}


def _as_cold(root: Path, tmp_path: Path, **options: object) -> None:
    """The incremental build below ``root/site`` equals a cold build, file for file."""
    cold = tmp_path / "cold" / "site"
    _build(root, cold, **options)
    assert _files(root / "site") == _files(cold)


def _edit(root: Path, name: str, change) -> None:
    """Rewrite a table with ``change`` applied to its rows (a list of dicts), then the index."""
    (path,) = Layout(root).table_files(name)  # the file, or the synthetic data's one part
    rows = change(pq.read_table(path).to_pylist())
    schema = tables.TABLES[name].schema
    tables.write_table(str(path),
                       tables.to_arrow(name, {f.name: [r[f.name] for r in rows] for f in schema}))
    _index(root, root / "index" / "motiondb.duckdb")


def _listing(site: Path, motion_id: str) -> set[str]:
    """The pages whose motion table lists the motion."""
    return {p.relative_to(site).as_posix() for p in site.rglob("*.html")
            if re.search(rf'<table class="motions">.*?motion/{motion_id}\.html.*?</table>',
                         p.read_text(encoding="utf-8"), re.S)}


def test_nothing_changed_makes_nothing(results: Path) -> None:
    report = _build(results)
    assert report.written == report.unchanged == report.removed == ()
    assert report.skipped == len(_files(results / "site"))


def test_one_motion_changed_makes_only_the_pages_that_show_it(results: Path,
                                                              tmp_path: Path) -> None:
    motion = "m00042"

    def comment(rows: list[dict]) -> list[dict]:
        for row in rows:
            if row["motion_id"] == motion:
                row["comment"] = "Re-annotated & checked"
        return rows

    _edit(results, "motions", comment)
    report = _build(results)
    lists = _listing(results / "site", motion)
    assert {"motions.5.html", f"subject/{_subject(results, motion)}.html"} <= lists
    assert _made(report) == {f"motion/{motion}.html", "data/index.js", *lists}
    assert len(_made(report)) == 2 + len(lists) < 30
    assert set(report.written) == {f"motion/{motion}.html", "data/index.js"}  # rows: no comment
    assert "Re-annotated &amp; checked" in (results / "site" / "motion" / f"{motion}.html"
                                            ).read_text(encoding="utf-8")
    _as_cold(results, tmp_path)


def _subject(root: Path, motion: str) -> str:
    rows = pq.read_table(root / "tables" / "motion_subjects.parquet").to_pylist()
    (subject,) = (r["subject_id"] for r in rows if r["motion_id"] == motion)
    return subject


def test_a_removed_motion_page_disappears(results: Path, tmp_path: Path) -> None:
    gone = "m00007"
    for name in ("motions", "motion_subjects", "motion_objects", "motion_tags", "files",
                 "fit_summary"):
        _edit(results, name, lambda rows: [r for r in rows if r["motion_id"] != gone])
    report = _build(results)
    assert f"motion/{gone}.html" in report.removed
    assert not (results / "site" / "motion" / f"{gone}.html").exists()
    assert "motions.13.html" in report.removed  # 120 motions: one list page less
    _as_cold(results, tmp_path)


def test_a_template_change_makes_every_page(results: Path, tmp_path: Path) -> None:
    templates = tmp_path / "templates"
    shutil.copytree(SITE_DIR / "templates", templates)
    base = templates / "base.html"
    base.write_text(base.read_text(encoding="utf-8").replace("built by MotionDB",
                                                             "built by MotionDB (edited)"))
    report = _build(results, templates=templates)
    pages = {p for p in _files(results / "site") if p.endswith(".html")}
    assert pages <= set(report.written) and len(pages) > MOTIONS
    assert report.skipped == len(_files(results / "site")) - len(_made(report))
    _as_cold(results, tmp_path, templates=templates)


def test_a_changed_gate_checks_every_file_again(results: Path, tmp_path: Path) -> None:
    gate = Gate(private_values_of("s999", {"name": "Quentin Zyxwab"}))
    report = _build(results, gate=gate)
    assert report.skipped == 0 and set(report.unchanged) == set(_files(results / "site"))
    assert _build(results, gate=gate).written == ()


def test_files_removed_or_edited_by_hand_are_made_again(results: Path, tmp_path: Path) -> None:
    site = results / "site"
    (site / "index.html").unlink()
    (site / "tree.html").write_text("edited", encoding="utf-8")
    (site / "stray.html").write_text("not made by the build", encoding="utf-8")
    report = _build(results)
    assert set(report.written) == {"index.html", "tree.html"}
    assert report.removed == ("stray.html",)
    _as_cold(results, tmp_path)


def test_an_unreadable_state_makes_every_file_again(results: Path, tmp_path: Path) -> None:
    state_path(results / "site").write_bytes(b"not an SQLite database")
    report = _build(results)
    assert report.skipped == 0 and _made(report) == set(_files(results / "site"))
    assert _build(results).skipped == len(_files(results / "site"))  # a new state was kept
    _as_cold(results, tmp_path)


def test_the_state_is_kept_outside_the_published_folder(results: Path) -> None:
    state = state_path(results / "site")
    assert state.is_file() and state.parent == results
    assert not [p for p in (results / "site").rglob(".*")]  # nothing hidden is published


def test_list_rows_moved_one_folder_down_equal_rows_rendered_there(synthetic: Path) -> None:
    catalog = load_catalog(synthetic / "tables")
    with connect(synthetic / "index" / "motiondb.duckdb") as con:
        tree, errors = index_tree(con), fit_errors(con)
    nodes = {n.id: {"id": n.id, "label": n.label, "path": tree.path(n.id)} for n in tree.nodes}
    macros = environment().get_template("_macros.html").module
    links = {root: {t: macros.tag_link(node, root) for t, node in nodes.items()}
             for root in ("", "../")}
    assert all(one_down(links[""][t]) == links["../"][t] for t in nodes)
    for record in motion_records(catalog, tree, errors):
        record = {**record, "subjects": [*record["subjects"], 'x" href="y']}
        assert one_down(macros.motion_row(record, links[""], "")) == macros.motion_row(
            record, links["../"], "../")


def _runs(motions: list[str], changed: str | None = None) -> dict:
    """Batch records of the site's stages for ``motions`` (one fingerprint ``changed``)."""
    return {stage: {m: MotionRun(m, "ok", f"{stage}-{m}-{'2' if m == changed else '1'}",
                                 {"manifest.json": "0" * 64})
                    for m in motions} for stage in SITE_STAGES}


def test_a_motion_with_unchanged_runs_is_kept_whole(results: Path, tmp_path: Path) -> None:
    """With the batch records, a motion whose record and runs are unchanged is kept without
    looking at its result folder; a changed run makes its page again; the rest is as cold."""
    motions = sorted(p.name for p in (results / "motions").iterdir())
    motion, page = motions[5], f"motion/{motions[5]}.html"
    notes = results / "motions" / motion / "notes.txt"
    assert not _made(_build(results, runs=_runs(motions)))  # records each motion's group
    notes.write_text("a new result file")
    kept = _build(results, runs=_runs(motions))
    assert not _made(kept)  # its result folder was not looked at
    assert page in _made(_build(results))  # without records it is
    notes.write_text("the result file changed")
    changed = _build(results, runs=_runs(motions, changed=motion))
    assert _made(changed) == {page}  # a changed run: its files are looked at
    (results / "site" / page).unlink()  # a kept group's file removed by hand is made again
    again = _build(results, runs=_runs(motions, changed=motion))
    assert set(again.written) == {page}
    _as_cold(results, tmp_path, runs=_runs(motions, changed=motion))


def test_example_queries_run_again_only_when_a_table_they_read_changed(
        results: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The SQL examples mostly read frame tables; a metadata edit reruns only those that read
    the edited table (the others' results are the last build's)."""
    ran: list[str] = []
    original = site.run_sql_examples
    monkeypatch.setattr(site, "run_sql_examples",
                        lambda con, examples: ran.extend(e.title for e in examples)
                        or original(con, examples))
    _build(results)
    assert ran == []
    _edit(results, "motions", lambda rows: [{**r, "comment": "edited"} for r in rows])
    _build(results)
    with connect(results / "index" / "motiondb.duckdb") as con:
        readers = [e.title for e in SQL_EXAMPLES if "motions" in read_tables(con, e.sql)]
    assert ran == readers and 0 < len(readers) < len(SQL_EXAMPLES)
    _as_cold(results, tmp_path)


def test_the_query_page_shows_the_first_results(results: Path, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(site, "SHOWN_ROWS", 2)
    _build(results)
    page = (results / "site" / "queries.html").read_text(encoding="utf-8")
    lists = re.findall(r"</code></h3>\n<p>(\d+) motions: (.*?) — ", page)
    count, links = next((int(n), links) for n, links in lists if int(n) > 2)
    assert links.count("<a href") == 2 and links.endswith(f"and {count - 2} more")
    assert re.search(r"<p>(\d+) rows; the first 2 shown\.</p>", page)
    _as_cold(results, tmp_path)
