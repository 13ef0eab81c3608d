"""The API's documentation in a browser that reaches nothing but the server (a lecture hall
or a CI runner without internet): /docs (Swagger UI) and /redoc (ReDoc) draw the operations
from the server's own files, and ask nothing of any other host."""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

from tests.browser.conftest import ARTIFACTS, VIEWPORT


@pytest.fixture
def offline(server, browser, request):
    """open(path) → a page of the server in a context where every request to another host is
    aborted; page.elsewhere lists those requests, page.errors the page's script errors."""
    context = browser.new_context(viewport=VIEWPORT)
    own = urlsplit(server.url).netloc
    elsewhere: list[str] = []

    def only_the_server(route):
        if urlsplit(route.request.url).netloc == own:
            route.continue_()
        else:
            elsewhere.append(route.request.url)
            route.abort("internetdisconnected")

    context.route("**/*", only_the_server)
    opened = []

    def open_page(path: str):
        page = context.new_page()
        page.errors, page.elsewhere = [], elsewhere
        page.on("pageerror", lambda e: page.errors.append(str(e)))
        page.goto(server.url + path, wait_until="load")
        opened.append(page)
        return page

    yield open_page
    if getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed:
        ARTIFACTS.mkdir(exist_ok=True)
        for i, page in enumerate(opened):
            page.screenshot(path=str(ARTIFACTS / f"{request.node.name}-{i}.png"))
    context.close()


def test_swagger_ui_shows_the_operations_without_internet(offline):
    page = offline("/docs")
    runs = page.locator(".opblock-summary-path", has_text="/api/runs").first
    runs.wait_for(timeout=60_000)
    paths = set(page.locator(".opblock-summary-path").all_inner_texts())
    assert {"/api/runs", "/api/sessions", "/api/health"} <= {p.strip() for p in paths}, paths
    assert page.locator(".opblock-summary-description", has_text="Run a trial to the end").count() == 1
    assert page.elsewhere == [] and page.errors == []


def test_redoc_shows_the_operations_without_internet(offline):
    page = offline("/redoc")
    page.locator("h2", has_text="Run a trial to the end").wait_for(timeout=60_000)
    assert page.locator("h2", has_text="Every recording: the shipped samples, runs and uploads").count() == 1
    # each operation's method and path in the right-hand panel
    assert page.get_by_text("/api/runs", exact=True).count() >= 2  # GET and POST
    assert page.elsewhere == [] and page.errors == []
