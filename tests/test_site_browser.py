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

from motiondb.paths import PROJECT_ROOT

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


def _walkthrough(browser: object, base: str, label: str) -> None:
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

    outside = [u for u in requests if not u.startswith((base, "data:", "blob:"))]
    assert not outside, outside
    assert not errors, errors
    page.close()


def test_site_from_file_url(browser: object, site: Path) -> None:
    _walkthrough(browser, site.resolve().as_uri(), "file")


def test_site_from_http_server(browser: object, server: str) -> None:
    _walkthrough(browser, server, "http")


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
