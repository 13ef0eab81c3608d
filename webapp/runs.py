"""Headless runs (POST /api/runs): a trial run to the end in a simulation worker, its result
and its MCAP log stored under the data directory as runs/<id>.json and runs/<id>.mcap.

Ids are random (uuid4 hex), never derived from the request, and only ids of that form are
looked up, so no request names a path.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import tempfile
import threading
import uuid
from pathlib import Path
from typing import Any

from webapp.simulations import Simulations

ID_PATTERN = re.compile(r"^[0-9a-f]{32}$")
RUN_TIMEOUT_S = 600.0  # a trial takes seconds; a run still going after this is stuck


class RunFailed(Exception):
    """A run could not be carried out (its worker died, or refused it)."""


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
        path = self.log_path(run_id)
        return path if path.is_file() else None


def run_now(simulations: Simulations, store: RunStore, config: dict, who: str = "run",
            timeout_s: float = RUN_TIMEOUT_S) -> dict:
    """Run a trial of config (TrialConfig fields) to the end in a worker and record its log;
    the `paperviz run --json` object with the run's id and log URL. AtCapacity if every slot
    is taken; RunFailed if the worker dies, refuses, or takes longer than timeout_s."""
    done = threading.Event()
    box: dict[str, Any] = {}

    def on_message(worker, kind: str, payload: Any) -> None:
        if kind in ("run-result", "error", "exited") and not done.is_set():
            box["kind"], box["payload"] = kind, payload
            done.set()

    run_id = store.new_id()
    store.folder.mkdir(parents=True, exist_ok=True)
    worker = simulations.acquire(f"{who} {run_id[:8]}", on_message)
    clean = False
    try:
        worker.send("run", {"config": config, "record": str(store.log_path(run_id))})
        if not done.wait(timeout_s):
            raise RunFailed(f"the run took longer than {timeout_s:.0f} s")
        kind, payload = box["kind"], box["payload"]
        if kind == "error":
            raise RunFailed(str(payload))
        if kind == "exited":
            raise RunFailed(f"the simulation process stopped (exit code {payload})")
        clean = True
    finally:
        simulations.release(worker, clean=clean)
    out = {**payload, "id": run_id, "log": f"/api/runs/{run_id}/log.mcap"}
    store.save(run_id, out)
    return out


async def execute(simulations: Simulations, store: RunStore, config: dict) -> dict:
    """run_now, off the event loop."""
    return await asyncio.to_thread(run_now, simulations, store, config)
