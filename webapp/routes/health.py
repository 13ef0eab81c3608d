"""GET /api/health: "warming" while the simulation kernels compile, then "ok"."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field

from paperviz import __version__

router = APIRouter(prefix="/api", tags=["health"])


class Health(BaseModel):
    status: Literal["warming", "ok"] = Field(description="warming: the simulation kernels are still compiling")
    version: str = Field(description="paperviz's version")


@router.get("/health", response_model=Health, summary="Is the server ready?")
def health(request: Request) -> Health:
    warm = request.app.state.simulations.warm.is_set()
    return Health(status="ok" if warm else "warming", version=__version__)
