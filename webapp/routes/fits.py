"""Fitting the simulator to a session: POST starts a fit (a job), GET says how far it got and
its result (paperviz.studies.fit; docs/fit.md)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Request
from pydantic import BaseModel, ConfigDict, Field

from paperviz.errors import InvalidParameter
from paperviz.studies.fit.parameters import DEFAULT_PARAMS, PARAMETERS
from paperviz.studies.fit.solve import MAX_ITERATIONS
from paperviz.sim.options import JsonInt
from webapp.fits import FitJob, FitJobs, FitsBusy
from webapp.routes.sessions import StoreDep, _found

router = APIRouter(prefix="/api/sessions", tags=["fits"])
RETRY_AFTER_S = 15  # a fit takes tens of seconds


class FitRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)  # JSON: true is not 1, "3" is not 3

    params: list[str] = Field(list(DEFAULT_PARAMS), min_length=1, description="The parameters to fit: "
                              + ", ".join(PARAMETERS) + " (TrialConfig field names are taken too).")
    max_iterations: JsonInt = Field(MAX_ITERATIONS, ge=1, le=100, description="Evaluations of the objective the "
                                "optimiser may make (the trials of each Jacobian come on top).")
    scan: bool = Field(True, description="First scan each parameter coarsely and start from the best point.")


class FitStatus(BaseModel):
    """A fit job: running (done of about total trials), done (result) or failed (error)."""

    model_config = ConfigDict(extra="allow")

    id: str = Field(description="the job's id (random)")
    session: str
    status: str = Field(description="running, done or failed")
    params: list[str]
    done: int = Field(description="trials run")
    total: int = Field(description="trials expected (an estimate until the fit ends)")
    result: dict[str, Any] | None = Field(description="paperviz fit --json's object: values, uncertainty, before, "
                                          "after (residuals), config (the fitted trial's parameters), …")
    error: str | None
    url: str = Field(description="where to ask for this job again")


def fits(request: Request) -> FitJobs:
    return request.app.state.fits


FitsDep = Annotated[FitJobs, Depends(fits)]


def _status(job: FitJob) -> dict:
    return {**job.to_dict(), "url": f"/api/sessions/{job.session_id}/fit/{job.id}"}


@router.post("/{session_id}/fit", status_code=202, response_model=FitStatus,
             summary="Fit the simulator to a session (starts a job)",
             responses={404: {"description": "no such session"},
                        422: {"description": "an unknown parameter name"},
                        429: {"description": "a fit is running already: try again after Retry-After s"}})
def start_fit(session_id: str, body: FitRequest, jobs: FitsDep, sessions: StoreDep) -> dict:
    """Starts fitting these parameters to the session's traces and triggers, from the
    simulator's defaults; the answer is the job, to be asked for at its `url` until its status
    is done (its `result`) or failed (its `error`). The same session and parameters asked
    again give the job already run (a fit is deterministic)."""
    s = _found(sessions, session_id)
    try:
        job = jobs.start(s, tuple(body.params), body.max_iterations, body.scan)
    except InvalidParameter as err:
        raise HTTPException(422, f"params {err.value!r}: must be {err.allowed}")
    except FitsBusy as err:
        raise HTTPException(429, f"{err}: try again in a few seconds", headers={"Retry-After": str(RETRY_AFTER_S)})
    return _status(job)


@router.get("/{session_id}/fit/{job_id}", response_model=FitStatus, summary="A fit's progress and result",
            responses={404: {"description": "no such session or fit"}})
def get_fit(session_id: str, job_id: str, jobs: FitsDep, sessions: StoreDep) -> dict:
    _found(sessions, session_id)
    job = jobs.get(job_id)
    if job is None or job.session_id != session_id:
        raise HTTPException(404, f"session {session_id!r} has no fit with the id {job_id!r}")
    return _status(job)
