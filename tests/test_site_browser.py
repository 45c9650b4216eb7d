"""The website in headless Chromium (Debian's package, driven by Playwright), from file:// and
from `python -m http.server`: home page, tag filter, query, motion page, 3D player, download.
Screenshots are saved under tmp/artefacts/site/."""

from __future__ import annotations

import io
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from motiondb.release.archive import build_release
from motiondb.resources import PROJECT_ROOT

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARTEFACTS = PROJECT_ROOT / "tmp" / "artefacts" / "site"

pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).exists(),
    reason="chromium is not installed (make setup runs `apt-get install -y chromium`)",
)


@pytest.fixture(scope="module")
def site(workflow_results: Path) -> Path:
    return workflow_results / "site"


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM, headless=True,
            args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"],
        )
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def server(site: Path) -> Iterator[str]:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    process = subprocess.Popen(
        [sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"],
        cwd=site, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(100):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.1).close()
                break
            except OSError:
                time.sleep(0.05)
        yield f"http://127.0.0.1:{port}"
    finally:
        process.terminate()
        process.wait(timeout=10)


def _page(browser: object, base: str) -> tuple[object, list[str], list[str]]:
    """A new page recording every request and every page error."""
    page = browser.new_page(viewport={"width": 1100, "height": 900}, accept_downloads=True)
    requests: list[str] = []
    errors: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    page.on("pageerror", lambda e: errors.append(str(e)))
    return page, requests, errors


def _shot(page: object, name: str) -> None:
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTEFACTS / f"{name}.png"), full_page=False)


def _walkthrough(browser: object, base: str, label: str, also: tuple[str, ...] = ()) -> None:
    """Home, motion list, facets, query, motion page, player and a download; no request may go
    anywhere but below base (and the prefixes in also)."""
    page, requests, errors = _page(browser, base)
    page.goto(f"{base}/index.html")
    assert page.locator("h1").first.inner_text() == "MotionDB synthetic sample"
    assert "14" in page.locator(".totals").inner_text()
    _shot(page, f"{label}-home")

    page.click("text=Motions")
    page.wait_for_selector("#results")
    assert page.locator("#static-list").is_hidden()
    assert page.locator("#results tbody tr").count() == 14
    page.locator('input[data-facet="has:imu"]').check()
    assert page.locator("#results tbody tr").count() == 1
    page.locator('input[data-facet="has:imu"]').uncheck()
    assert page.locator("fieldset.facet input[data-facet^='tag:']").count() > 5
    page.locator("fieldset.facet label", has_text="bipedal (").locator("input").check()
    expected = page.evaluate("MotionQuery.run('locomotion/bipedal', MOTIONDB_INDEX).length")
    assert page.locator("#results tbody tr").count() == expected == 11  # walks and the run
    page.locator("fieldset.facet label", has_text="bipedal (").locator("input").uncheck()
    page.locator("fieldset.facet label", has_text="walk (").locator("input").check()
    assert page.locator("#results tbody tr").count() == 10
    _shot(page, f"{label}-tag-filter")
    page.locator("fieldset.facet label", has_text="walk (").locator("input").uncheck()
    page.fill("#q", "run OR (walk AND NOT slow)")
    page.wait_for_function("document.getElementById('result-count').textContent"
                           ".startsWith('8 motions')")
    ids = page.locator("#results tbody tr td:first-child a").all_inner_texts()
    assert "run_forward" in ids and "walk_slow" not in ids
    page.fill("#q", "walk run")
    assert "operator" in page.locator("#query-error").inner_text()
    _shot(page, f"{label}-query")

    page.goto(f"{base}/motion/walk_slow.html")
    assert "<script>" in page.locator(".comment").inner_text()  # shown as text, not run
    page.wait_for_function("window.MotionPlayer && window.MotionPlayer.draws > 0")
    page.click("#player-play")
    page.wait_for_function("window.MotionPlayer.frame > 10", timeout=20000)
    state = page.evaluate("({...window.MotionPlayer})")
    assert state["renderer"] in ("webgl", "2d")
    canvas = page.locator("#player-canvas").screenshot()
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(canvas)).convert("RGB"), dtype=float)
    assert pixels.std(axis=(0, 1)).max() > 5.0, "the player canvas is blank"
    _shot(page, f"{label}-player")
    with page.expect_download() as download:
        page.locator("a[download]", has_text="walk_slow.c3d").click()
    saved = ARTEFACTS / f"{label}-download.c3d"
    download.value.save_as(saved)
    assert saved.read_bytes()[1] == 0x50  # a C3D file: parameter section marker in byte 2

    outside = [u for u in requests if not u.startswith((base, "data:", "blob:", *also))]
    assert not outside, outside
    assert not errors, errors
    page.close()


def test_site_from_file_url(browser: object, site: Path) -> None:
    # pages also look for the release beside the site (../release/release.js)
    release = (site.parent / "release").resolve().as_uri() + "/"
    _walkthrough(browser, site.resolve().as_uri(), "file", also=(release,))


def test_site_from_http_server(browser: object, server: str) -> None:
    _walkthrough(browser, server, "http")


def test_downloads_page_shows_the_release_beside_the_site(
    browser: object, site: Path, workflow_results: Path, tmp_path: Path
) -> None:
    results = tmp_path / "results"  # results/site and results/release, as published
    results.mkdir()
    (results / "site").symlink_to(site.resolve(), target_is_directory=True)
    index = build_release(workflow_results, workflow_results / "sample", results / "release",
                          part_max_mb=15)
    base = (results / "site").as_uri()
    page, requests, errors = _page(browser, base)
    page.goto(f"{base}/downloads.html")
    rows = page.locator("#release table.files tbody tr")
    assert rows.count() == len(index["archives"]) >= 2
    for k, archive in enumerate(index["archives"]):
        row = rows.nth(k)
        assert archive["sha256"] in row.inner_text()
        link = row.locator("a")
        assert link.inner_text() == archive["file"]
        assert link.evaluate("a => a.href") == (results / "release" / archive["file"]).as_uri()
    sums = (results / "release" / "SHA256SUMS").read_text()
    assert page.locator("#release pre").inner_text().strip() == sums.strip()
    _shot(page, "downloads-release")
    page.goto(f"{base}/index.html")
    summary = page.locator("#release-summary").inner_text()
    assert index["version"] in summary and f"{len(index['archives'])} archives" in summary
    assert not errors, errors
    assert all(u.startswith((base, (results / "release").as_uri())) for u in requests), requests
    page.close()


def test_downloads_page_without_a_release(browser: object, site: Path, tmp_path: Path) -> None:
    (tmp_path / "site").symlink_to(site.resolve(), target_is_directory=True)
    base = (tmp_path / "site").as_uri()
    page, _, errors = _page(browser, base)
    page.goto(f"{base}/downloads.html")
    assert "snakemake release" in page.locator("#release").inner_text()
    assert page.locator("#release table").count() == 0 and not errors
    page.close()


def test_core_browsing_without_javascript(browser: object, site: Path) -> None:
    context = browser.new_context(java_script_enabled=False)
    page = context.new_page()
    page.goto(f"{site.resolve().as_uri()}/tree.html")
    page.click("ul.tree a:text-is('walk')")
    assert page.locator("table.motions tbody tr").count() == 10
    page.click("table.motions a:text-is('walk_slow')")
    assert page.locator("svg.chart").count() >= 3
    page.goto(f"{site.resolve().as_uri()}/motions.html")
    assert page.locator("#static-list table.motions tbody tr").count() == 14
    _shot(page, "nojs-motions")
    context.close()
