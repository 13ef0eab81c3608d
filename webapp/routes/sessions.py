"""Recorded sessions: list, upload, read (summary, camera frames, series, the log), delete."""

from __future__ import annotations

import base64
import binascii
import math
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, File, HTTPException, Query, Request, UploadFile
from fastapi.responses import FileResponse, JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from paperviz.log.decode import DECODERS
from paperviz.log.errors import LogError
from paperviz.log.series import series
from webapp.sessions import Session, SessionStore, UploadRefused

router = APIRouter(prefix="/api/sessions", tags=["sessions"])
FORMATS = {"jpeg": "image/jpeg", "png": "image/png"}
SERIES_TOPICS = tuple(t for t in DECODERS if t != "/camera/image")  # frames: /frame
SeriesTopic = Literal[SERIES_TOPICS]  # type: ignore[valid-type]  # an enum in the OpenAPI: clients see the choices
# A time in a recording: MCAP log times are unsigned ns, so ≥ 0; 1e10 s (the year 2286 as a
# Unix time) still holds a log stamped with wall-clock times. Outside: a 422 naming the parameter.
MAX_TIME_S = 1e10


def log_time(description: str):
    """A query parameter that is a time (s) in a recording: finite, from 0 to MAX_TIME_S."""
    return Query(description=f"{description}: seconds of the recording's log time, 0 to {MAX_TIME_S:g}",
                 ge=0, le=MAX_TIME_S, allow_inf_nan=False)


class SessionOutcome(BaseModel):
    success: bool | None = Field(description="null when the recording says nothing (a robot's)")
    failure: str | None
    shape_sequence: list[str] = Field(description="the shapes the sheet went through, A–E")


class SessionInfo(BaseModel):
    """One recording as the API shows it (Session.to_dict: never its path on the server)."""

    model_config = ConfigDict(extra="allow")

    id: str = Field(description="the session's id: a shipped sample's name, or 32 random hex digits")
    kind: Literal["sample", "run", "upload"]
    deletable: bool = Field(description="a run or an upload (never a shipped sample)")
    label: str = Field(description="one line for people")
    source: str | None = Field(description="simulator, hardware, or null (an MCAP file that is not a paperviz log)")
    synthetic: bool
    operation: str | None
    paper: str | None
    trigger: str | None
    seed: int | None
    program: str | None
    outcome: SessionOutcome
    outcome_from: str | None = Field(description="metadata, message, or null")
    duration_s: float
    start_s: float
    end_s: float
    messages: int
    topics: dict[str, int] = Field(description="topic → message count")
    profile: str
    size_bytes: int
    indexed: bool
    recovered: bool
    note: str | None


class SessionList(BaseModel):
    sessions: list[SessionInfo]


def store(request: Request) -> SessionStore:
    return request.app.state.sessions


StoreDep = Annotated[SessionStore, Depends(store)]


def _found(sessions: SessionStore, session_id: str) -> Session:
    s = sessions.get(session_id)
    if s is None:
        raise HTTPException(404, f"no session has the id {session_id!r}")
    return s


@router.get("", response_model=SessionList, summary="Every recording: the shipped samples, runs and uploads")
def list_sessions(sessions: StoreDep,
                  operation: Literal["two-handed", "one-handed"] | None = None,
                  outcome: Literal["success", "failure", "unknown"] | None = None,
                  source: Literal["simulator", "hardware"] | None = None) -> dict:
    """Summaries (operation, paper, trigger, outcome, duration, source, topics…), each with its
    `id`; the filters keep only the sessions that match."""
    def keep(s: Session) -> bool:
        d = s.summary
        won = "unknown" if d.success is None else "success" if d.success else "failure"
        return ((operation is None or d.operation == operation) and (source is None or d.source == source)
                and (outcome is None or outcome == won))
    return {"sessions": [s.to_dict() for s in sessions.list(keep)]}


@router.post("", status_code=201, response_model=SessionInfo, summary="Upload a recording (.mcap; a raw rosbag2 is converted)",
             responses={400: {"description": "not an MCAP, damaged, or a bag that cannot be converted"},
                        403: {"description": "uploads are turned off"},
                        413: {"description": "over the size limit"},
                        507: {"description": "the server's disk is full or read-only"}})
async def upload(request: Request, sessions: StoreDep, file: UploadFile = File(...)) -> dict:
    if not request.app.state.settings.allow_uploads:
        raise HTTPException(403, "uploads are turned off on this server")
    try:
        s = await run_in_threadpool(sessions.add_upload, file.file, file.filename or "")
    except UploadRefused as err:
        status = 413 if err.__class__.__name__ == "UploadTooLarge" else 400
        raise HTTPException(status, str(err))
    except OSError as err:  # the data folder full or read-only: nothing of the file is kept
        raise HTTPException(507, f"the server could not store the upload: {err.strerror or 'its disk refused it'}")
    return s.to_dict()


@router.get("/{session_id}", response_model=SessionInfo, summary="One session's summary", responses={404: {"description": "no such session"}})
def get_session(session_id: str, sessions: StoreDep) -> dict:
    return _found(sessions, session_id).to_dict()


@router.get("/{session_id}/log.mcap", response_class=FileResponse, summary="The session's MCAP file",
            responses={200: {"content": {"application/octet-stream": {}}}, 404: {"description": "no such session"}})
def get_log(session_id: str, sessions: StoreDep) -> FileResponse:
    s = _found(sessions, session_id)
    return FileResponse(s.path, media_type="application/octet-stream", filename=f"{s.id}.mcap")


@router.get("/{session_id}/frame", summary="The camera frame nearest a time, as the camera stored it",
            responses={200: {"content": {"image/jpeg": {}, "image/png": {}}}, 404: {"description": "no session or no frames"}})
def get_frame(session_id: str, sessions: StoreDep,
              t: Annotated[float, log_time("the time")]) -> Response:
    s = _found(sessions, session_id)
    reader = sessions.reader(s)
    try:
        before = reader.at(t, ["/camera/image"]).get("/camera/image")
        after = next(iter(reader.messages("/camera/image", start_s=t)), None)
    except LogError as err:
        raise HTTPException(422, f"the session's file is damaged here: {err.reason}")
    candidates = [m for m in (before, after) if m is not None]
    if not candidates:
        raise HTTPException(404, f"session {s.id!r} has no camera frames")
    m = min(candidates, key=lambda m: abs(m.time_s - t))
    try:
        data = m.data
        pixels = base64.b64decode(data["data"], validate=True)
        media = FORMATS[data["format"]]
    except (LogError, KeyError, TypeError, binascii.Error):
        raise HTTPException(422, f"the camera frame at {m.time_s:.3f} s cannot be read")
    return Response(pixels, media_type=media, headers={"X-Frame-Time": f"{m.time_s:.6f}"})


@router.get("/{session_id}/series", summary="A topic's data over a time range, as JSON arrays",
            responses={404: {"description": "no such session"}, 422: {"description": "a bad topic or range"}})
def get_series(session_id: str, sessions: StoreDep,
               topic: Annotated[SeriesTopic, Query(description="one of " + ", ".join(SERIES_TOPICS))],
               start: Annotated[float | None, log_time("from this time (default: the first message)")] = None,
               end: Annotated[float | None, log_time("up to this time, excluded (default: past the last)")] = None
               ) -> JSONResponse:
    if start is not None and end is not None and end < start:
        raise HTTPException(422, "end must not be before start")
    s = _found(sessions, session_id)
    try:
        data = series(sessions.reader(s), topic, start, end)
    except LogError as err:
        raise HTTPException(422, f"the session's file cannot be read there: {err.reason}")
    return JSONResponse(_json_safe(data))


@router.delete("/{session_id}", status_code=204, summary="Delete a run or an upload (never a shipped sample)",
               responses={403: {"description": "deleting is off, or a shipped sample"}, 404: {"description": "no such session"}})
def delete_session(session_id: str, request: Request, sessions: StoreDep) -> Response:
    s = _found(sessions, session_id)
    if not request.app.state.settings.allow_delete:
        raise HTTPException(403, "deleting sessions is turned off on this server")
    if s.kind == "sample":
        raise HTTPException(403, "the shipped samples cannot be deleted")
    sessions.delete(s)
    return Response(status_code=204)


def _json_safe(value):
    """NaN and infinities become null (JSON has neither)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value
