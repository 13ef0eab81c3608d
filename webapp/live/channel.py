"""One tab's link to a simulation worker, as a state machine (STYLE habit 14).

    IDLE ──start──▶ STARTING    a worker is taken from the pool, then sent the start
    STARTING ──"started"──▶ RUNNING   (STARTING again if Run was pressed meanwhile: that start follows)
    STARTING ──"result"──▶ STARTING   the previous run ended; the start on its way plays on this worker
    STARTING ──"error"──▶ STOPPING    the worker refused the start (unless another follows)
    RUNNING ──start──▶ STARTING       the same worker closes its run and starts the next
    RUNNING ──"result"──▶ IDLE        the worker goes back to the pool, then the result is shown
    STARTING, RUNNING ──stop──▶ STOPPING   "stop" sent: the worker is ours until it answers
    STOPPING ──"stopped"──▶ IDLE      the worker goes back clean
    STOPPING ──start──▶ STARTING      the same worker starts the next run
    any ──"exited"──▶ IDLE            the process died: the worker is discarded, the tab told why
                                      (unless it was stopping)

One start is on its way at a time: a Run pressed while one is replaces the one waiting
behind it (the last press wins). Every message and command moves the state under one lock;
what is said to the tab (`ChannelEvents`) is said outside it, in the order of the messages.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import threading
from typing import Any, Protocol

from webapp.workers.worker import exit_reason
from webapp.simulations import Simulations

log = logging.getLogger("paperviz.live")


class State(enum.Enum):
    IDLE = "idle"
    STARTING = "starting"
    RUNNING = "running"
    STOPPING = "stopping"


@dataclasses.dataclass(frozen=True)
class StartRequest:
    """What the worker's "start" command carries, and the run's name on the page."""

    config: dict  # TrialConfig fields
    what_if: str | None
    speed: float
    label: str

    def message(self) -> dict:
        return {"config": self.config, "what_if": self.what_if, "speed": self.speed}


class ChannelEvents(Protocol):
    """What a channel tells its tab, from the worker's reader thread (or a GUI thread)."""

    def started(self, setup: Any, label: str) -> None: ...
    def frame(self, frame: Any) -> None: ...
    def result(self, result: dict) -> None: ...
    def refused(self, message: str) -> None: ...
    def exited(self, why: str) -> None: ...
    def changed(self) -> None: ...  # a worker taken or given back: the watch lists change


class WorkerChannel:
    """The worker of one tab (see the module docstring). who: the pool's name for the tab."""

    def __init__(self, simulations: Simulations, who: str, events: ChannelEvents) -> None:
        self.simulations = simulations
        self.who = who
        self.events = events
        self._lock = threading.Lock()
        self.state = State.IDLE
        self.worker: Any = None
        self._next: StartRequest | None = None  # the start to send when the one on its way is answered
        self._sent: StartRequest | None = None  # the start on its way (STARTING)
        self._taking: object | None = None  # the pool request of a STARTING without a worker yet
        self.closed = False

    # ----------------------------------------------------------------------- commands

    def start(self, request: StartRequest) -> None:
        """Run pressed. Blocks while a worker is taken from the pool (the first start waits for
        the kernels to compile); AtCapacity when every slot is busy."""
        with self._lock:
            if self.closed:
                return
            if self.state is State.STARTING:
                if self.worker is None:
                    self._sent = request  # still taking a worker: this start goes instead
                else:
                    self._next = request
                return
            if self.state in (State.RUNNING, State.STOPPING):
                self._send_start(request)
                return
            token = object()
            self.state, self._sent, self._taking = State.STARTING, request, token
        try:
            worker = self.simulations.acquire(self.who, self.on_message)
        except BaseException:
            with self._lock:
                if self._taking is token:
                    self.state, self._sent, self._taking = State.IDLE, None, None
            raise
        with self._lock:
            wanted = self._taking is token and not self.closed
            if wanted:
                self.worker, self._taking = worker, None
                self._send_start(self._sent)
        if not wanted:  # reset or closed meanwhile: give it back
            self.simulations.release(worker)

    def stop(self) -> None:
        """Reset, or the tab closed: the run ends and the worker goes back once it says so."""
        with self._lock:
            self._next = None
            if self.state is State.STARTING and self.worker is None:
                self.state, self._sent, self._taking = State.IDLE, None, None
            elif self.state in (State.STARTING, State.RUNNING):
                self.state, self._sent = State.STOPPING, None
                self.worker.send("stop")

    def close(self) -> None:
        """The tab went away: stop, and take no start again."""
        with self._lock:
            self.closed = True
        self.stop()

    def send(self, cmd: str, arg: Any = None) -> bool:
        """A playback command (pause, resume, step, speed) to the run; False without one. A
        speed also goes with the starts not sent yet (the run plays at the speed last set)."""
        with self._lock:
            if cmd == "speed":
                if self._sent is not None and self.worker is None:
                    self._sent = dataclasses.replace(self._sent, speed=arg)
                if self._next is not None:
                    self._next = dataclasses.replace(self._next, speed=arg)
            if self.state in (State.STARTING, State.RUNNING) and self.worker is not None:
                return self.worker.send(cmd, arg)
        return False

    @property
    def busy(self) -> bool:
        """The tab holds a worker that plays (or is about to play) a run."""
        return self.state in (State.STARTING, State.RUNNING) and self.worker is not None

    def _send_start(self, request: StartRequest) -> None:  # with the lock held, a worker at hand
        self.state, self._sent = State.STARTING, request
        self.worker.send("start", request.message())

    # ----------------------------------------------------------------------- the worker's messages

    def on_message(self, worker: Any, kind: str, payload: Any) -> None:
        """The worker's reader thread: every message the worker sends (the pool binds it)."""
        give_back = None
        with self._lock:
            if worker is not self.worker:
                return  # a worker this tab already gave back
            state = self.state
            if kind == "started" and state is State.STARTING:
                label = self._sent.label
                if self._next is not None:
                    self._send_start(self._next)
                    self._next = None
                else:
                    self.state, self._sent = State.RUNNING, None
            elif kind == "result" and state is State.RUNNING:
                # The worker goes back first, so a Run pressed on seeing the result gets one.
                self.state, self.worker, give_back = State.IDLE, None, (worker, True)
            elif kind == "error" and state is State.STARTING:
                if self._next is not None:
                    self._send_start(self._next)
                    self._next = None
                else:
                    self.state, self._sent = State.STOPPING, None
                    worker.send("stop")
            elif kind == "stopped" and state is State.STOPPING:
                self.state, self.worker, give_back = State.IDLE, None, (worker, True)
            elif kind == "exited":
                self.state, self.worker, self._sent, self._next = State.IDLE, None, None, None
                give_back = (worker, False)
                if state is State.STOPPING:
                    kind = "gone"  # it was being stopped anyway: nothing to tell the tab
            elif kind in ("frame", "result") and state is State.STARTING:
                pass  # the previous run's last frames and result: shown, its worker kept
            elif kind == "frame" and state is State.RUNNING:
                pass
            elif kind == "error" and state is State.RUNNING:
                pass  # a playback command refused
            else:
                return  # "ready", "stopped" of a stop overtaken by a start, a stopped run's frames
        if give_back is not None:
            self.simulations.release(*give_back)
        if kind == "started":
            self.events.started(payload, label)
        elif kind == "frame":
            self.events.frame(payload)
        elif kind == "result":
            self.events.result(payload)
        elif kind == "error":
            self.events.refused(str(payload))
        elif kind == "exited":
            self.events.exited(exit_reason(payload))
        if give_back is not None:
            self.events.changed()
