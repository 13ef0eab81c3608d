"""Headless runs (POST /api/runs): a trial run to the end in a simulation worker, its result
and its MCAP log stored under the data directory as runs/<id>.json and runs/<id>.mcap.

Ids are random (uuid4 hex), never derived from the request, and only ids of that form are
looked up, so no request names a path.

Every run has a record from its start: status "running", then "finished" (the result),
"failed" (its worker died, refused it, or the disk filled: the reason says which) or
"interrupted" (the server stopped, or crashed, while it ran: found at the next start by
`recover`). A run that did not finish keeps its recording as runs/<id>.mcap.partial, which
the reader recovers; it is never listed as a session.
"""

from __future__ import annotations

import asyncio
import errno
import json
import os
import re
import tempfile
import threading
import uuid
from pathlib import Path
from typing import Any

from paperviz.log.writer import partial_path
from webapp.workers.worker import exit_reason
from webapp.simulations import Simulations

ID_PATTERN = re.compile(r"^[0-9a-f]{32}$")
RUN_TIMEOUT_S = 600.0  # a trial takes seconds; a run still going after this is stuck


class RunFailed(Exception):
    """A run could not be carried out (its worker died, or refused it); run_id names its
    record (None when none could be written), disk_full when the disk could not take it."""

    def __init__(self, reason: str, run_id: str | None = None, disk_full: bool = False) -> None:
        self.reason = reason
        self.run_id = run_id
        self.disk_full = disk_full
        super().__init__(reason)


class RunStore:
    """Results and logs of headless runs, in folder (created on first use)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def new_id(self) -> str:
        return uuid.uuid4().hex

    def log_path(self, run_id: str) -> Path:
        return self.folder / f"{run_id}.mcap"

    def _result_path(self, run_id: str) -> Path:
        return self.folder / f"{run_id}.json"

    def valid(self, run_id: str) -> bool:
        return bool(ID_PATTERN.match(run_id))

    def save(self, run_id: str, result: dict) -> None:
        """Write the result atomically (a temporary file renamed into place)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=f".{run_id}.", suffix=".json.tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(result, f)
        os.replace(tmp, self._result_path(run_id))

    def partial_log(self, run_id: str) -> Path:
        return partial_path(self.log_path(run_id))

    def record(self, run_id: str, status: str, reason: str, **extra: Any) -> dict:
        """Write a run's record that is not a result (running, failed, interrupted); with a
        partial log, where to download it."""
        out = {"id": run_id, "status": status, "reason": reason, **extra}
        if status != "running" and self.partial_log(run_id).is_file():
            out["log"] = f"/api/runs/{run_id}/log.mcap"
        self.save(run_id, out)
        return out

    def ids(self) -> list[str]:
        """Every run with a record, oldest first."""
        try:
            entries = [(p.stat().st_mtime_ns, p.stem) for p in self.folder.glob("*.json") if self.valid(p.stem)]
        except OSError:
            return []
        return [run_id for _, run_id in sorted(entries)]

    def recover(self) -> list[str]:
        """At start: a run still "running" (the server stopped or crashed during it), or a
        partial log without a record, is marked interrupted. The ids marked."""
        marked = []
        try:
            partials = {p.name[: -len(".mcap.partial")] for p in self.folder.glob("*.mcap.partial")}
        except OSError:
            return marked
        for run_id in sorted({*self.ids(), *partials}):
            if not self.valid(run_id):
                continue
            rec = self.load(run_id)
            if rec is None or rec.get("status") == "running":
                try:
                    self.record(run_id, "interrupted", "the server stopped while this run was going")
                except OSError:
                    continue
                marked.append(run_id)
        return marked

    def load(self, run_id: str) -> dict | None:
        if not self.valid(run_id):
            return None
        try:
            return json.loads(self._result_path(run_id).read_text(encoding="utf-8"))
        except (FileNotFoundError, ValueError):
            return None

    def log(self, run_id: str) -> Path | None:
        if not self.valid(run_id):
            return None
        for path in (self.log_path(run_id), self.partial_log(run_id)):
            if path.is_file():
                return path
        return None


def run_now(simulations: Simulations, store: RunStore, config: dict, who: str = "run",
            timeout_s: float = RUN_TIMEOUT_S) -> dict:
    """Run a trial of config (TrialConfig fields) to the end in a worker and record its log;
    the `paperviz run --json` object with the run's id and log URL. AtCapacity if every slot
    is taken; RunFailed if the worker dies, refuses, or takes longer than timeout_s, or the
    disk cannot take the run (its record then says failed, or interrupted when the server
    was stopping)."""
    done = threading.Event()
    box: dict[str, Any] = {}

    def on_message(worker, kind: str, payload: Any) -> None:
        if kind in ("run-result", "error", "exited") and not done.is_set():
            box["kind"], box["payload"] = kind, payload
            done.set()

    run_id = store.new_id()
    try:
        store.folder.mkdir(parents=True, exist_ok=True)
        store.record(run_id, "running", "", config=config)
    except OSError as err:
        raise RunFailed(_disk_reason(err), disk_full=True) from None
    try:
        worker = simulations.acquire(f"{who} {run_id[:8]}", on_message)
    except BaseException:
        store.folder.joinpath(f"{run_id}.json").unlink(missing_ok=True)  # it never started
        raise
    clean = False
    try:
        worker.send("run", {"config": config, "record": str(store.log_path(run_id))})
        if not done.wait(timeout_s):
            _fail(store, run_id, "failed", f"the run took longer than {timeout_s:.0f} s")
        kind, payload = box["kind"], box["payload"]
        if kind == "error":
            disk = isinstance(payload, dict) and payload.get("errno") in (errno.ENOSPC, errno.EDQUOT, errno.EROFS)
            message = payload["message"] if isinstance(payload, dict) else str(payload)
            _fail(store, run_id, "failed", message, disk_full=disk)
        if kind == "exited":
            if simulations.closed:
                _fail(store, run_id, "interrupted", "the server stopped while this run was going")
            _fail(store, run_id, "failed", exit_reason(payload))
        clean = True
    finally:
        simulations.release(worker, clean=clean)
    out = {**payload, "status": "finished", "id": run_id, "log": f"/api/runs/{run_id}/log.mcap"}
    try:
        store.save(run_id, out)
    except OSError as err:
        raise RunFailed(_disk_reason(err), run_id, disk_full=True) from None
    return out


def _fail(store: RunStore, run_id: str, status: str, reason: str, disk_full: bool = False) -> None:
    """Record why a run did not finish (if the disk lets us) and raise RunFailed."""
    try:
        store.record(run_id, status, reason)
    except OSError as err:
        # No "running" record left behind: the partial log alone makes it interrupted at the next start.
        store.folder.joinpath(f"{run_id}.json").unlink(missing_ok=True)
        raise RunFailed(f"{reason}; its record could not be written either ({err.strerror})",
                        None, disk_full=True) from None
    raise RunFailed(reason, run_id, disk_full=disk_full)


def _disk_reason(err: OSError) -> str:
    return f"the server could not store the run: {err.strerror or err}"


async def execute(simulations: Simulations, store: RunStore, config: dict) -> dict:
    """run_now, off the event loop."""
    return await asyncio.to_thread(run_now, simulations, store, config)
