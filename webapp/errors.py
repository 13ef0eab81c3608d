"""Sentences for what FastAPI refuses before a route runs: a body that is not JSON at all is
told so ("the body is not valid JSON", where it broke), not listed as fields it lacks nor
answered "There was an error parsing the body"."""

from __future__ import annotations

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException


def not_json(exc: RequestValidationError) -> JSONResponse | None:
    """422 saying the body is not valid JSON, for a body that failed to parse or was not sent
    as JSON (another Content-Type: FastAPI hands the route its bytes); None for any other
    refusal (a JSON body with wrong fields: the route's own answer)."""
    errors = exc.errors()
    if any(tuple(e.get("loc", ())) == ("body",) and isinstance(e.get("input"), bytes) for e in errors):
        return _refused("the body is not valid JSON as sent: send it as Content-Type: application/json")
    broken = next((e for e in errors if e.get("type") == "json_invalid"), None)
    if broken is None:
        return None
    loc = list(broken.get("loc") or [])
    where = f" at character {loc[1]}" if len(loc) > 1 and isinstance(loc[1], int) else ""
    why = (broken.get("ctx") or {}).get("error")
    return _refused("the body is not valid JSON" + (f": {why}{where}" if why else where))


def _refused(message: str) -> JSONResponse:
    return JSONResponse(status_code=422,
                        content={"detail": [{"loc": ["body"], "msg": message, "type": "json_invalid"}]})


def not_text(request: Request, exc: HTTPException) -> JSONResponse | None:
    """400 saying the body is not valid JSON, for a JSON body that is not even UTF-8 text (FastAPI
    answers it "There was an error parsing the body"); None for any other HTTPException (the
    starlette one: FastAPI raises that for a body it cannot read)."""
    json_body = "json" in request.headers.get("content-type", "application/json")
    if exc.status_code != 400 or not isinstance(exc.__cause__, UnicodeDecodeError) or not json_body:
        return None
    return JSONResponse(status_code=400, content={"detail": "the body is not valid JSON: it is not UTF-8 text"})
