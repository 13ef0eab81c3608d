"""B's simulations, each run once: a simulation with the same parameters by the same code is
the stored run of the first time it was asked for (paperviz.replay.simulation_key), not a
new one per page load or per fit.

The index is a file per key, `<runs>/simulations/<key>.json` naming the run (its id, the
code version and the configuration, for whoever reads the folder): it outlives a restart,
and a run deleted since (its session gone) is simply run again. A lock file per key, held
with flock while the run is looked up or made, lets the first of several pages asking at
once run it and the others wait for it and reuse it, in this process or another.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator

from paperviz.replay.simulation_key import code_version, simulation_key
from webapp.runs import RUN_TIMEOUT_S, RunFailed, run_now

if TYPE_CHECKING:
    from webapp.sessions import Session

INDEX = "simulations"
LOCK_POLL_S = 0.1


def simulated_session(app: Any, config: dict, who: str, timeout_s: float = RUN_TIMEOUT_S) -> tuple["Session | None", bool]:
    """The stored run of config (TrialConfig fields) by this code as a session, run now on a
    simulation worker when there is none; and whether it was reused. app: the server's state
    (runs, sessions, simulations). AtCapacity / RunFailed as run_now; the session is None
    when the run's log cannot be read."""
    key = simulation_key(config)
    folder = Path(app.runs.folder) / INDEX
    folder.mkdir(parents=True, exist_ok=True)
    index = folder / f"{key}.json"
    with _held(folder / f"{key}.lock", timeout_s):
        stored = _indexed(app, index)
        if stored is not None:
            return stored, True
        result = run_now(app.simulations, app.runs, config, who=who, timeout_s=timeout_s)
        _write(index, {"run": result["id"], "code": code_version(), "config": config})
        return app.sessions.get(result["id"]), False


def _indexed(app: Any, index: Path) -> "Session | None":
    try:
        run_id = json.loads(index.read_text(encoding="utf-8")).get("run")
    except (OSError, ValueError, AttributeError):
        return None
    return app.sessions.get(run_id) if isinstance(run_id, str) else None


def _write(index: Path, entry: dict) -> None:
    """The entry written whole or not at all (a temporary file renamed into place)."""
    fd, tmp = tempfile.mkstemp(dir=index.parent, prefix=f".{index.stem}.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump(entry, f)
    os.replace(tmp, index)


@contextlib.contextmanager
def _held(path: Path, timeout_s: float) -> Iterator[None]:
    """An exclusive flock on path, waited for up to timeout_s (RunFailed after that)."""
    with open(path, "a+b") as f:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise RunFailed(f"this simulation is still being run for another page after {timeout_s:.0f} s")
                time.sleep(LOCK_POLL_S)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
