"""The replay page: GET /replay opens a view (webapp/replay/views.py) and serves viser's page
pointed at that view's websocket, /replay/ws/<token>, carried by the relay."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Query, Request, WebSocket
from fastapi.responses import HTMLResponse

from webapp.relay import relay
from webapp.replay.views import TooManyViews
from webapp.routes.pages import viser_page

router = APIRouter(tags=["pages"])

# Before viser's own script reads the address: its websocket goes to this page's view.
POINT_AT_VIEW = """<script>(function () {
  var p = new URLSearchParams(location.search);
  p.set("websocket", (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/replay/ws/" + TOKEN);
  history.replaceState(null, "", location.pathname + "?" + p.toString());
})();</script>"""


@router.get("/replay", response_class=HTMLResponse, summary="Replay recordings side by side",
            responses={503: {"description": "too many replay pages are open"}})
def replay_page(request: Request,
                a: Annotated[str | None, Query(max_length=100, description="a session id for A")] = None,
                b: Annotated[str | None, Query(max_length=100, description="a session id for B, sim (a simulation "
                                               "with A's parameters) or fit (with parameters fitted to A)")] = None,
                t: Annotated[float | None, Query(allow_inf_nan=False, description="time (s) to open at")] = None,
                align: Annotated[str | None, Query(max_length=60, description="start, trigger, switch:<phase>, "
                                                   "shape:<A–E>")] = None,
                offset: Annotated[float | None, Query(ge=-10, le=10, allow_inf_nan=False)] = None,
                fit: Annotated[str | None, Query(max_length=100, description="with b=fit: the parameters to fit, "
                                                 "a comma list (default bending,drag)")] = None) -> HTMLResponse:
    state = {k: v for k, v in {"a": a, "b": b, "t": t, "align": align, "offset": offset, "fit": fit}.items()
             if v is not None}
    try:
        token = request.app.state.replay.open(state)
    except TooManyViews as err:
        return HTMLResponse(f"<p>{err}: close one and reload this page.</p>", status_code=503)
    head = POINT_AT_VIEW.replace("TOKEN", json.dumps(token))
    return HTMLResponse(viser_page("paperviz · replay", head))


@router.websocket("/replay/ws/{token}")
async def replay_socket(ws: WebSocket, token: str) -> None:
    await relay(ws, ws.app.state.replay.port(token))
