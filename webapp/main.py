"""The web app, assembled: settings, the simulation pool, the Viser scene server on
loopback, the live hub, the routes. Nothing here computes anything.

`create_app(settings)` builds the FastAPI app; its lifespan starts the simulation pool (the
first worker compiles the kernels: /api/health says "warming" until then; with a cluster
configured, Ray actors on it) and the Viser
server (bound to 127.0.0.1 on a port the OS picks; browsers reach it only through /live),
and stops both on shutdown.
"""

from __future__ import annotations

import contextlib
import io
import logging

import viser
from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler, request_validation_exception_handler
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException

from paperviz import __version__
from webapp.config import Settings
from webapp.errors import not_json, not_text
from webapp.live.hub import LiveHub
from webapp.openapi import document_errors
from webapp.origin import OriginGuard
from webapp.replay.page import ReplayPage
from webapp.replay.views import ReplayViews
from webapp.fits import FitJobs
from webapp.routes import api_docs, fits, health, live, pages, replay, runs, sessions
from webapp.runs import RunStore
from webapp.sessions import SessionStore
from webapp.simulations import open_simulations
from webapp.upload_limit import UploadLimit

log = logging.getLogger("paperviz.server")

DESCRIPTION = """A simulated robot hand bends paper without creasing it, switching its actions when a
high-speed camera sees an edge go straight. Run trials headless here; watch them live at /live."""


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        stack = contextlib.ExitStack()
        for run_id in app.state.runs.recover():  # runs the last server was carrying out when it stopped
            log.warning("run %s was interrupted by a server stop; it is listed as interrupted", run_id)
        sims = stack.enter_context(open_simulations(settings))
        with contextlib.redirect_stdout(io.StringIO()):  # its banner names a port users must not use
            scene = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        app.state.simulations = sims
        app.state.viser = scene
        app.state.hub = LiveHub(scene, sims)
        app.state.replay = ReplayViews(lambda client, state, view: ReplayPage(client, state, app.state))
        log.info("live scene server on loopback port %d; %d simulation slots", scene.get_port(), sims.cap)
        try:
            yield
        finally:
            sims.close()  # first: what still runs when the stop's grace is over is interrupted now
            app.state.replay.close()
            app.state.fits.close()
            app.state.hub.close()
            scene.stop()
            stack.close()

    # /docs and /redoc are api_docs': their scripts from this server, not a CDN.
    app = FastAPI(title="paperviz", version=__version__, description=DESCRIPTION, lifespan=lifespan,
                  docs_url=None, redoc_url=None)
    app.state.settings = settings
    app.state.runs = RunStore(settings.runs_dir)
    app.state.sessions = SessionStore(settings.data_dir, max_upload_bytes=settings.max_upload_bytes)
    app.state.fits = FitJobs(app.state.sessions, cluster=getattr(settings, "cluster", None))
    # An upload over the limit is refused before any of it is read.
    app.add_middleware(UploadLimit, paths=("/api/sessions",), limit_bytes=lambda: settings.max_upload_bytes)
    # Outside that: a foreign origin (or an upload to a server with uploads off) is refused first.
    app.add_middleware(OriginGuard, settings=settings)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        if (answer := not_json(exc)) is not None:
            return answer
        if request.url.path == "/api/runs" and request.method == "POST":
            return runs.invalid_run(request, exc)
        return await request_validation_exception_handler(request, exc)

    @app.exception_handler(HTTPException)
    async def _refused(request: Request, exc: HTTPException):
        return not_text(request, exc) or await http_exception_handler(request, exc)

    for module in (pages, health, runs, sessions, fits, live, replay):
        app.include_router(module.router)
    api_docs.mount(app)
    document_errors(app)
    return app
