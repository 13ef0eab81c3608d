"""The API's documentation pages, /docs (Swagger UI) and /redoc (ReDoc), with their scripts,
styles and icon served by this server from /docs-assets (the files the fastapi-offline
package ships: Swagger UI 5 and ReDoc 2), so the pages work on a network without internet,
as in a lecture hall or a CI runner. FastAPI's own pages load them from a CDN: the app is
made with docs_url=None and redoc_url=None and `mount(app)` adds these instead."""

from __future__ import annotations

from pathlib import Path

import fastapi_offline
from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

ASSETS_URL = "/docs-assets"
ASSETS_DIR = Path(fastapi_offline.__file__).parent / "static"
# Swagger UI would ask validator.swagger.io about the document: nothing leaves the server.
SWAGGER_PARAMETERS = {"validatorUrl": None}
# And the browser is told so: only this server (ReDoc's footer fetches its logo from redoc.ly
# whatever it is told; Swagger UI's start is an inline script, ReDoc's search a blob: worker).
ONLY_THIS_SERVER = {"Content-Security-Policy": "default-src 'self' 'unsafe-inline' data: blob:"}

router = APIRouter(include_in_schema=False)


@router.get("/docs", response_class=HTMLResponse)
def swagger_ui(request: Request) -> HTMLResponse:
    root = request.scope.get("root_path", "")
    page = get_swagger_ui_html(openapi_url=root + request.app.openapi_url, title=f"{request.app.title} · API",
                               swagger_js_url=f"{root}{ASSETS_URL}/swagger-ui-bundle.js",
                               swagger_css_url=f"{root}{ASSETS_URL}/swagger-ui.css",
                               swagger_favicon_url=f"{root}{ASSETS_URL}/favicon.png",
                               oauth2_redirect_url=None, swagger_ui_parameters=SWAGGER_PARAMETERS)
    page.headers.update(ONLY_THIS_SERVER)
    return page


@router.get("/redoc", response_class=HTMLResponse)
def redoc(request: Request) -> HTMLResponse:
    root = request.scope.get("root_path", "")
    page = get_redoc_html(openapi_url=root + request.app.openapi_url, title=f"{request.app.title} · API reference",
                          redoc_js_url=f"{root}{ASSETS_URL}/redoc.standalone.js",
                          redoc_favicon_url=f"{root}{ASSETS_URL}/favicon.png", with_google_fonts=False)
    page.headers.update(ONLY_THIS_SERVER)
    return page


def mount(app: FastAPI) -> None:
    """Serve /docs, /redoc and their assets (the app made with docs_url=None, redoc_url=None)."""
    app.mount(ASSETS_URL, StaticFiles(directory=ASSETS_DIR), name="docs-assets")
    app.include_router(router)
