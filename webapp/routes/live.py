"""The live scene's websocket on the server's own port (webapp.relay), and the live demo's status."""

from __future__ import annotations

from fastapi import APIRouter, Request, WebSocket
from pydantic import BaseModel, Field

from webapp.relay import relay

router = APIRouter(tags=["live"])


@router.websocket("/live")
async def live_socket(ws: WebSocket) -> None:
    await relay(ws, ws.app.state.viser.get_port())


class LiveTab(BaseModel):
    id: int
    running: bool = Field(description="it has a simulation of its own")
    watching: int | None = Field(description="the tab whose simulation it watches")


class LiveStatus(BaseModel):
    clients: int = Field(description="tabs connected to the live demo")
    simulations: int = Field(description="simulations running now (live tabs and API runs)")
    cap: int = Field(description="how many may run at once")
    tabs: list[LiveTab]


@router.get("/api/live", response_model=LiveStatus, tags=["live"], summary="Who is on the live demo")
def live_status(request: Request) -> LiveStatus:
    return LiveStatus(**request.app.state.hub.stats())
