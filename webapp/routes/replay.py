"""The replay page: GET /replay parks its link's state under a token (webapp/replay/views.py)
and serves viser's page pointed at /replay/ws/<token>, whose websocket claims the token and
is carried by the relay to that page's own viser server."""

from __future__ import annotations

import asyncio
import json
from typing import Annotated

from fastapi import APIRouter, Query, Request, WebSocket
from fastapi.responses import HTMLResponse

from webapp.relay import relay
from webapp.replay.views import PENDING_S, TooManyViews
from webapp.routes.pages import viser_page

router = APIRouter(tags=["pages"])

# Before viser's own script reads the address: its websocket goes to this page's view.
POINT_AT_VIEW = """<script>(function () {
  var p = new URLSearchParams(location.search);
  p.set("websocket", (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/replay/ws/" + TOKEN);
  history.replaceState(null, "", location.pathname + "?" + p.toString());
})();</script>"""

REFUSED = """<!doctype html><title>paperviz · replay: not now</title>
<p style="font: 1.2em sans-serif; margin: 2em">The replay page cannot open: {message}.</p>"""


@router.get("/replay", response_class=HTMLResponse, summary="Replay recordings side by side",
            responses={429: {"description": "too many replay pages are open or opening from this address",
                             "content": {"text/html": {}}},
                       503: {"description": "too many replay pages are open on the server",
                             "content": {"text/html": {}}}})
def replay_page(request: Request,
                a: Annotated[str | None, Query(max_length=100, description="a session id for A")] = None,
                b: Annotated[str | None, Query(max_length=100, description="a session id for B, sim (a simulation "
                                               "with A's parameters) or fit (with parameters fitted to A)")] = None,
                t: Annotated[float | None, Query(ge=0, le=1e10, allow_inf_nan=False,
                                                 description="time (s) to open at")] = None,
                align: Annotated[str | None, Query(max_length=60, description="start, trigger, switch:<phase>, "
                                                   "shape:<A–E>")] = None,
                offset: Annotated[float | None, Query(ge=-10, le=10, allow_inf_nan=False)] = None,
                fit: Annotated[str | None, Query(max_length=100, description="with b=fit: the parameters to fit, "
                                                 "a comma list (default bending,drag)")] = None) -> HTMLResponse:
    state = {k: v for k, v in {"a": a, "b": b, "t": t, "align": align, "offset": offset, "fit": fit}.items()
             if v is not None}
    try:
        token = request.app.state.replay.open(state, request.client.host if request.client else "")
    except TooManyViews as err:
        return HTMLResponse(REFUSED.format(message=err), status_code=err.status,
                            headers={"Retry-After": str(int(PENDING_S))})
    head = POINT_AT_VIEW.replace("TOKEN", json.dumps(token))
    return HTMLResponse(viser_page("paperviz · replay", head))


@router.websocket("/replay/ws/{token}")
async def replay_socket(ws: WebSocket, token: str) -> None:
    views = ws.app.state.replay
    try:
        port = await asyncio.to_thread(views.port, token)  # starts the page's viser server
    except TooManyViews as err:
        await ws.close(code=1013, reason=str(err)[:120])  # try again later
        return
    if port is None:  # unknown, forgotten, or another socket's: that one's view is left alone
        await relay(ws, None)
        return
    try:
        await relay(ws, port)
    finally:
        await asyncio.to_thread(views.close_view, token)
