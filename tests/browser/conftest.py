"""Browser tests: one real server (`paperviz serve`) and one Debian chromium per module,
driven by Playwright. A failing test leaves a screenshot of every page it had open in
test-artifacts/ (CI keeps that folder)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.net import Server

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 1200, "height": 800}  # software WebGL: every pixel costs CPU the simulations need


def chromium_path() -> str:
    path = os.environ.get("PAPERVIZ_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-headless-shell")
    if not path:
        pytest.fail("the browser tests need Debian's chromium: apt-get install chromium (or set PAPERVIZ_CHROMIUM)")
    return path


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    data = tmp_path_factory.mktemp("served")
    for sample in (ROOT / "sessions").glob("*.mcap"):  # the shipped samples, as a fresh install has them
        shutil.copy(sample, data / sample.name)
    s = Server(data)
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def pages(browser, request):
    """open() a new page (a tab of its own); each page's errors are kept in page.errors."""
    opened = []

    def open_page(url: str):
        page = browser.new_page(viewport=VIEWPORT)
        page.errors = []
        page.on("pageerror", lambda e: page.errors.append(str(e)))
        page.goto(url, wait_until="load")
        opened.append(page)
        return page

    yield open_page
    failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
    for i, page in enumerate(opened):
        if failed and not page.is_closed():
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / f"{request.node.name}-{i}.png"))
        if not page.is_closed():
            page.close()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.when == "call":
        item.rep_call = rep
