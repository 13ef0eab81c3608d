"""Fits of the simulator to recorded sessions (POST /api/sessions/{id}/fit, the replay page's
"Simulate with fitted parameters"): each a job run on a background thread, so no request
and no page waits for it, its trials on a process pool of its own (spawned: the server has
threads) or, with a cluster configured (settings.cluster, PAPERVIZ_CLUSTER), as Ray tasks.

At most `max_running` fits at once (each takes `workers` cores beside the simulation slots);
a finished fit is kept (the last KEPT), so the same session and parameters asked again get
the same answer at once: a fit is deterministic. Job ids are random, never derived from a
request.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import threading
import time
import uuid
from collections import OrderedDict
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Iterator

from paperviz.errors import PaperVizError
from paperviz.log.errors import LogError
from paperviz.replay.fit_target import target_of
from paperviz.studies.fit.parameters import parse_params
from paperviz.studies.fit.solve import MAX_ITERATIONS, FitResult, fit
from paperviz.studies.fit.target import FitError
from webapp.sessions import Session, SessionStore

log = logging.getLogger("paperviz.fits")

KEPT = 32  # finished fits kept in memory
WORKERS = 2  # processes of a local fit


class FitsBusy(Exception):
    def __init__(self, running: int) -> None:
        self.running = running
        super().__init__(f"{running} fit{'s are' if running > 1 else ' is'} running already (one at a time on this "
                         "server)")


class FitCancelled(PaperVizError):
    """The server is shutting down."""


@dataclass
class FitJob:
    """One fit: its session, parameters and state ("running", "done" or "failed"), trials done
    of an estimated total, the result (paperviz.studies.fit.solve.FitResult) or the error."""

    id: str
    session_id: str
    params: tuple[str, ...]
    max_iterations: int
    scan: bool = True
    status: str = "running"
    done: int = 0
    total: int = 0
    result: FitResult | None = None
    error: str | None = None
    started_s: float = field(default_factory=time.time)
    finished_s: float | None = None
    finished: threading.Event = field(default_factory=threading.Event, repr=False)

    def to_dict(self) -> dict:
        return {"id": self.id, "session": self.session_id, "status": self.status, "params": list(self.params),
                "max_iterations": self.max_iterations, "scan": self.scan, "done": self.done,
                "total": max(self.total, self.done),
                "result": None if self.result is None else self.result.to_dict(), "error": self.error,
                "started_s": round(self.started_s, 3),
                "finished_s": None if self.finished_s is None else round(self.finished_s, 3)}


class FitJobs:
    """The server's fits (see the module docstring)."""

    def __init__(self, sessions: SessionStore, cluster: str | None = None, workers: int = WORKERS,
                 max_running: int = 1) -> None:
        self.sessions = sessions
        self.cluster = cluster
        self.workers = workers
        self.max_running = max_running
        self._lock = threading.Lock()
        self._jobs: OrderedDict[str, FitJob] = OrderedDict()
        self._closed = threading.Event()

    def start(self, session: Session, params: str | tuple[str, ...] | list[str],
              max_iterations: int = MAX_ITERATIONS, scan: bool = True) -> FitJob:
        """A fit of the session: one running or done for the same session and parameters, else
        a new one. InvalidParameter for bad params; FitsBusy when max_running fits run."""
        names = parse_params(params)
        with self._lock:
            for job in reversed(self._jobs.values()):
                if (job.session_id, job.params, job.max_iterations, job.scan) == \
                        (session.id, names, max_iterations, scan) and job.status != "failed":
                    return job
            running = sum(1 for j in self._jobs.values() if j.status == "running")
            if running >= self.max_running:
                raise FitsBusy(running)
            job = FitJob(uuid.uuid4().hex, session.id, names, max_iterations, scan)
            self._jobs[job.id] = job
            while len(self._jobs) > KEPT:
                oldest = next((k for k, j in self._jobs.items() if j.status != "running"), None)
                if oldest is None:
                    break
                del self._jobs[oldest]
        threading.Thread(target=self._run, args=(job, session), daemon=True, name=f"paperviz-fit-{job.id[:8]}").start()
        return job

    def get(self, job_id: str) -> FitJob | None:
        with self._lock:
            return self._jobs.get(job_id) if isinstance(job_id, str) else None

    def close(self) -> None:
        """Stop the running fits (at their next trial) and forget them."""
        self._closed.set()

    def _run(self, job: FitJob, session: Session) -> None:
        def progress(done: int, total: int) -> None:
            job.done, job.total = done, total
            if self._closed.is_set():
                raise FitCancelled("the server is shutting down")

        try:
            path = self.sessions.playable(session)  # a robot's raw bag: its converted log
            with self._executor() as pool:
                job.result = fit(target_of(path), job.params, executor=pool, progress=progress,
                                 max_iterations=job.max_iterations, scan=job.scan)
            job.status = "done"
            log.info("fit of %s (%s): %s in %d trials, %.1f s", session.id, ",".join(job.params),
                     job.result.values, job.result.evaluations, job.result.wall_s)
        except PaperVizError as err:  # said without the session's path on the server
            why = err.why if isinstance(err, FitError) else err.reason if isinstance(err, LogError) else str(err)
            job.error, job.status = " ".join(why.split()), "failed"
        except Exception as err:  # noqa: BLE001 - shown to the user, and logged for us
            log.exception("fit of %s failed", session.id)
            job.error, job.status = f"{type(err).__name__}: {err}", "failed"
        finally:
            job.finished_s = time.time()
            job.finished.set()

    @contextlib.contextmanager
    def _executor(self) -> Iterator[Executor]:
        if self.cluster:
            from paperviz.studies.executors import open_executor

            with open_executor(self.cluster) as pool:
                yield pool
            return
        # spawned, not forked: the server's threads (viser, the event loop) must not be copied
        pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))
        try:
            yield pool
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
