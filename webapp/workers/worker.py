"""Simulation worker processes: one live trial each, played at its speed, frames sent back.

numba's kernels hold the GIL, so every simulation runs in a process of its own (spawned,
never forked from the threaded server). The process imports paperviz and compiles or loads
the kernels first (a short warm-up trial), says "ready", then takes commands on its pipe:

    ("start", {"config": {...TrialConfig fields}, "what_if": name or None, "speed": x})
        → ("started", SceneSetup)
    ("pause", None) · ("resume", None) · ("step", None) · ("speed", x)
    ("stop", None)  → ("stopped", None)          ("quit", None) → the process ends
    ("run", {"config": {...}, "record": path})  → ("run-result", dict): a headless trial run
        to the end at full speed, its log recorded (the API's POST /api/runs); a log that
        cannot be written (the disk full) → ("error", {"message", "errno"}), the partial kept

and sends ("frame", DisplayFrame) at the page's redraw rate, ("result", dict) when the
trial ends, ("error", message) when a command cannot be carried out. `SimWorker` is the
server's side: it starts the process, sends commands and hands what comes back to a
callback from a reader thread; a process that dies says so with ("exited", exit code).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import signal
import threading
import time
from typing import Any, Callable

log = logging.getLogger("paperviz.live")

IDLE_POLL_S = 0.5


def _warm_up() -> None:
    """Load (or compile, the first time) every numba kernel a live trial uses."""
    from paperviz.sim.config import TrialConfig
    from paperviz.sim.trial import Trial

    frames = Trial(TrialConfig("one-handed", "vision", "paper-sim")).frames()
    for _ in range(3):
        next(frames)
    frames.close()


def _trial(arg: dict):
    """The Trial a command asks for: {"config": TrialConfig fields, "what_if": a preset or None}."""
    from paperviz.sim.what_if import what_if
    from paperviz.sim.config import config_from_dict
    from paperviz.sim.run import make_trial

    config = config_from_dict(arg["config"])
    program = what_if(arg["what_if"]).program(config.spec()) if arg.get("what_if") else None
    return make_trial(config, program)


def _headless(arg: dict) -> dict:
    from paperviz.recording import record_trial

    return record_trial(_trial(arg), arg.get("record")).to_dict()


def worker_main(conn) -> None:  # runs in the worker process
    from paperviz.errors import PaperVizError
    from paperviz.view.display import SceneSetup
    from paperviz.view.live import LiveRun

    _warm_up()
    conn.send(("ready", None))
    run: LiveRun | None = None
    while True:
        playing = run is not None and not run.done and not run.clock.paused
        if conn.poll(0.004 if playing else IDLE_POLL_S):
            try:
                cmd, arg = conn.recv()
            except (EOFError, OSError):
                return  # the server went away
            try:
                if cmd == "quit":
                    return
                if cmd == "run":
                    try:
                        conn.send(("run-result", _headless(arg)))
                    except OSError as err:  # the disk full or read-only: say so, and keep serving
                        conn.send(("error", {"message": f"the run's log could not be written: {err.strerror or err} "
                                                        "(what was recorded is kept in its partial log)",
                                             "errno": err.errno}))
                elif cmd == "start":
                    if run is not None:
                        run.close()
                    run = LiveRun(_trial(arg), speed=float(arg.get("speed", 1.0)))
                    conn.send(("started", SceneSetup.of(run.trial.setup)))
                elif cmd == "stop":
                    if run is not None:
                        run.close()
                    run = None
                    conn.send(("stopped", None))
                elif run is not None and cmd == "pause":
                    run.pause()
                elif run is not None and cmd == "resume":
                    run.resume()
                elif run is not None and cmd == "step":
                    run.step_frame()
                elif run is not None and cmd == "speed":
                    run.set_speed(float(arg))
            except (PaperVizError, TypeError, ValueError) as err:
                conn.send(("error", str(err)))
        if run is not None and not run.done:
            frame = run.advance()
            if frame is not None:
                conn.send(("frame", frame))
            if run.done:
                conn.send(("result", run.result.to_dict()))
                run = None


def exit_reason(code: int | None) -> str:
    """Why a worker process stopped, from its exit code, in words."""
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"the simulation process was killed ({name})"
    return f"the simulation process stopped (exit code {code})"


def deliver(worker: Any, kind: str, payload: Any) -> None:
    """Hand one message to worker.on_message ("ready" sets worker.ready first); a callback
    that fails is logged, so it cannot kill the reader that called it."""
    if kind == "ready":
        worker.ready.set()
    try:
        worker.on_message(worker, kind, payload)
    except Exception:
        log.exception("live: handling a %r message failed", kind)


class SimWorker:
    """The server's handle on one worker process.

    on_message(worker, kind, payload) is called from the worker's reader thread for every
    message (and ("exited", exit code) once the process is gone).
    """

    def __init__(self, on_message: Callable[["SimWorker", str, Any], None]) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self.process = ctx.Process(target=worker_main, args=(child,), daemon=True, name="paperviz-sim")
        self.process.start()
        child.close()
        self.ready = threading.Event()
        self.on_message = on_message
        self.started_at = time.monotonic()
        self._send_lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True, name="paperviz-sim-reader")
        self._reader.start()

    @property
    def pid(self) -> int | None:
        return self.process.pid

    @property
    def alive(self) -> bool:
        return self.process.is_alive()

    def send(self, cmd: str, arg: Any = None) -> bool:
        """Send a command; False if the process is gone."""
        with self._send_lock:
            try:
                self._conn.send((cmd, arg))
                return True
            except (BrokenPipeError, EOFError, OSError):
                return False

    def _read(self) -> None:
        while True:
            try:
                kind, payload = self._conn.recv()
            except (EOFError, OSError):
                break
            deliver(self, kind, payload)
        self.process.join(timeout=5.0)
        deliver(self, "exited", self.process.exitcode)

    def close(self, timeout_s: float = 2.0) -> None:
        """Ask the process to end; kill it if it does not within timeout_s."""
        if self.process.is_alive():
            self.send("quit")
            self.process.join(timeout_s)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout_s)
        try:
            self._conn.close()
        except OSError:
            pass
