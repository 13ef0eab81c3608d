"""The pages: the landing page at / and the live demo at /live (viser's client page, whose
websocket comes back to /live on this same port)."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path

import viser
from fastapi import APIRouter
from fastapi.responses import HTMLResponse

router = APIRouter(tags=["pages"])


@lru_cache(maxsize=1)
def _landing() -> str:
    return resources.files("webapp").joinpath("static/index.html").read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _viser_html() -> str:
    return (Path(viser.__file__).parent / "client" / "build" / "index.html").read_text(encoding="utf-8")


def viser_page(title: str, head: str = "") -> str:
    """viser's client page titled `title`, with `head` (e.g. a script) first in its <head>,
    so it runs before viser's own module reads the page's address."""
    html = _viser_html().replace("<title>Viser</title>", f"<title>{title}</title>", 1)
    return html.replace("<head>", "<head>" + head, 1) if head else html


@router.get("/", response_class=HTMLResponse, summary="What paperviz is, and where to go")
def landing() -> HTMLResponse:
    return HTMLResponse(_landing())


@router.get("/live", response_class=HTMLResponse, summary="The live demo (a simulation of your own)")
def live_page() -> HTMLResponse:
    return HTMLResponse(viser_page("paperviz · live"))
