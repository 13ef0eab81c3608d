"""Simulations as Ray actors on a cluster's workers: the same command loop as a local worker
process (`webapp.workers.worker.worker_main`), its pipe replaced by two mailboxes in the actor.

The server's side, `RayWorker`, has SimWorker's interface (ready, alive, on_message, send,
close), so the pool, the live tabs and the API runs use either without knowing which:

- a command is a fire-and-forget actor call `put(seq, cmd, arg)`; the actor runs calls on a
  few threads, so it hands them to the loop in `seq` order, not in arrival order;
- a reader thread on the server calls `take(wait)` again and again: every message the loop
  sent since, pickled together (a batch of bytes: what the server unpickles owns its arrays,
  as from a pipe), or after `wait` seconds an empty batch;
- the loop's `send` blocks while MAX_QUEUED messages wait, as a full pipe blocks;
- the actor reserves one CPU (Ray's default for an actor is none once placed), so the cluster
  runs at most its CPU count of simulations;
- an actor that dies (its node lost, killed, out of memory) makes the reader's `take` fail:
  the worker says ("exited", DIED_EXIT_CODE), as a dead process says ("exited", its code).
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import pickle
import threading
import time
from collections import deque
from types import ModuleType
from typing import Any, Callable

from webapp.workers.worker import deliver, worker_main

log = logging.getLogger("paperviz.live")

TAKE_WAIT_S = 0.5  # how long one take() waits for a message before returning an empty batch
MAX_QUEUED = 64  # messages waiting in the actor before the loop's send blocks (a pipe's buffer)
DIED_EXIT_CODE = -1  # what an actor that died reports as its exit code
ACTOR_THREADS = 4  # the loop, take, put, and one to spare


class _Mailboxes:
    """Commands in (in seq order), messages out; the loop's end. Lives in the actor."""

    def __init__(self) -> None:
        self._cv = threading.Condition()
        self._inbox: dict[int, tuple[str, Any]] = {}
        self._next = 0
        self._out: deque = deque()
        self.ended = False

    # the loop's side: a multiprocessing Connection's poll / recv / send
    def poll(self, timeout: float) -> bool:
        with self._cv:
            return self._cv.wait_for(lambda: self._next in self._inbox, timeout)

    def recv(self) -> tuple[str, Any]:
        with self._cv:
            self._cv.wait_for(lambda: self._next in self._inbox)
            msg = self._inbox.pop(self._next)
            self._next += 1
            return msg

    def send(self, msg: tuple[str, Any]) -> None:
        with self._cv:
            self._cv.wait_for(lambda: len(self._out) < MAX_QUEUED)
            self._out.append(msg)
            self._cv.notify_all()

    # the server's side
    def put(self, seq: int, msg: tuple[str, Any]) -> None:
        with self._cv:
            self._inbox[seq] = msg
            self._cv.notify_all()

    def take(self, wait_s: float) -> tuple[list, bool]:
        with self._cv:
            self._cv.wait_for(lambda: self._out or self.ended, wait_s)
            batch = list(self._out)
            self._out.clear()
            self._cv.notify_all()
            return batch, self.ended and not batch

    def end(self) -> None:
        with self._cv:
            self.ended = True
            self._cv.notify_all()


class SimActor:
    """One simulation's actor (made a Ray actor class by RayWorker)."""

    def __init__(self) -> None:
        self.mail = _Mailboxes()

    def run(self) -> int:
        """The command loop, until "quit": 0, or 1 if it failed."""

        try:
            worker_main(self.mail)
            return 0
        except Exception:
            log.exception("live: a simulation actor's loop failed")
            return 1
        finally:
            self.mail.end()

    def put(self, seq: int, cmd: str, arg: Any) -> None:
        self.mail.put(seq, (cmd, arg))

    def take(self, wait_s: float) -> bytes | None:
        """The messages sent since the last take, pickled; None once the loop ended."""
        batch, over = self.mail.take(wait_s)
        return None if over else pickle.dumps(batch, protocol=pickle.HIGHEST_PROTOCOL)


def cluster_cpus(ray: ModuleType) -> int:
    """The CPUs of every node of the cluster Ray is connected to."""
    return int(ray.cluster_resources().get("CPU", 0))


class RayWorker:
    """The server's handle on one simulation actor (SimWorker's interface).

    on_message(worker, kind, payload) is called from the reader thread for every message,
    and ("exited", code) once: 0 after "quit", 1 if the loop failed, DIED_EXIT_CODE if the
    actor died."""

    _count = itertools.count(1)

    def __init__(self, ray: ModuleType, on_message: Callable[["RayWorker", str, Any], None]) -> None:
        self._ray = ray
        self.name = f"paperviz-sim-{next(self._count)}"
        actor_class = ray.remote(SimActor).options(num_cpus=1, max_concurrency=ACTOR_THREADS, max_restarts=0)
        self._actor = actor_class.remote()
        self._loop = self._actor.run.remote()
        self.ready = threading.Event()
        self.on_message = on_message
        self.started_at = time.monotonic()
        self._seq = itertools.count()
        self._send_lock = threading.Lock()
        self._alive = True
        self._closing = False
        self._reader = threading.Thread(target=self._read, daemon=True, name="paperviz-actor-reader")
        self._reader.start()

    @property
    def pid(self) -> str:
        """Not an OS process id: the name this worker's logs use."""
        return self.name

    @property
    def alive(self) -> bool:
        return self._alive

    def send(self, cmd: str, arg: Any = None) -> bool:
        """Send a command (not waited for); False if the actor is known to be gone."""
        if not self._alive:
            return False
        with self._send_lock:  # seq order is submission order
            try:
                self._actor.put.remote(next(self._seq), cmd, arg)
                return True
            except Exception:  # the connection to the cluster is gone
                log.warning("live: %s: a command could not be sent", self.name, exc_info=True)
                return False

    def _read(self) -> None:
        code = DIED_EXIT_CODE
        while True:
            try:
                blob = self._ray.get(self._actor.take.remote(TAKE_WAIT_S))
            except Exception as err:  # RayActorError and kin: the actor (or its node) is gone
                if not self._closing:
                    log.warning("live: %s died: %s", self.name, type(err).__name__)
                break
            if blob is None:  # the loop ended
                try:
                    code = int(self._ray.get(self._loop, timeout=5.0))
                except Exception:
                    code = DIED_EXIT_CODE
                break
            for kind, payload in pickle.loads(blob):
                deliver(self, kind, payload)
        self._alive = False
        with contextlib.suppress(Exception):  # it may be gone already
            self._ray.kill(self._actor)
        deliver(self, "exited", code)

    def close(self, timeout_s: float = 2.0) -> None:
        """Ask the actor's loop to end; kill the actor if it does not within timeout_s."""
        self._closing = True
        if self._alive:
            self.send("quit")
            with contextlib.suppress(Exception):  # it may be gone already
                self._ray.wait([self._loop], timeout=timeout_s)
        with contextlib.suppress(Exception):  # it may be gone already
            self._ray.kill(self._actor)
        self._alive = False

