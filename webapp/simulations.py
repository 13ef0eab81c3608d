"""The server's simulation processes: at most `cap` simulations at once, live tabs and API
runs together (each takes a core), and a warmed-up spare so a Run starts at once.

The first worker compiles (or loads from NUMBA_CACHE_DIR / the package cache) every numba
kernel before it says it is ready; until then the server reports "warming". Workers are
reused: one given back clean waits idle for the next simulation (at most cap + 1 processes
live at once, so a classroom restarting runs costs no new processes); one that died or
misbehaved is closed and a fresh one replaces it.

With a cluster configured (settings.cluster, PAPERVIZ_CLUSTER) the workers are Ray actors
on the cluster's workers instead (`webapp.workers.actor.RayWorker`, the same interface) and the
cap is the cluster's CPU count, unless max_simulations is set explicitly.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, Callable

from webapp.workers.worker import SimWorker

if TYPE_CHECKING:
    from webapp.config import Settings

log = logging.getLogger("paperviz.simulations")

READY_TIMEOUT_S = 300.0  # a first start compiles the kernels (about a minute on 2 cores)


class AtCapacity(Exception):
    """Every simulation slot is taken."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        super().__init__(f"all {cap} simulations are running (the cap is {cap}, one per core)")


class Simulations:
    """Hands out worker processes for simulations, never more than cap at once.

    spawn(on_message) makes a worker: a local process (SimWorker) unless told otherwise."""

    def __init__(self, cap: int, spawn: Callable[[Callable[[Any, str, Any], None]], Any] = SimWorker) -> None:
        self.cap = cap
        self._spawn = spawn
        self._lock = threading.Lock()
        self._busy: dict[int, tuple[SimWorker, str]] = {}  # id(worker) → (worker, who)
        self._idle: list[SimWorker] = []  # ready (or warming up) for the next simulation
        self._closed = False
        self.warm = threading.Event()  # the kernels are compiled: a worker said ready

    # -- lifecycle

    def start(self) -> None:
        """Start the first worker (it warms the kernels up)."""
        with self._lock:
            self._spawn_spare()

    def close(self) -> None:
        """The server stops: every worker ends. A busy one is killed at once (what it runs is
        interrupted, and its caller told so, rather than left a moment to finish: a run
        still going when a stop's grace is over is cut off, not sometimes finished); an idle
        one is asked to quit. Closing again does nothing."""
        with self._lock:
            self._closed = True
            busy = [w for w, _ in self._busy.values()]
            idle, self._idle = self._idle, []
            self._busy.clear()
        for w in busy:
            w.close(timeout_s=0.0)
        for w in idle:
            w.close(timeout_s=1.0)

    def _spawn_spare(self) -> None:
        """One idle worker at hand, within cap + 1 processes (call with the lock held)."""
        if self._closed or self._idle or len(self._busy) >= self.cap + 1:
            return
        self._idle.append(self._spawn(self._idle_message))

    def _idle_message(self, worker: SimWorker, kind: str, payload: Any) -> None:
        if kind == "ready":
            self.warm.set()
        elif kind == "exited":
            with self._lock:
                if worker in self._idle:
                    log.warning("an idle simulation worker exited (code %s); starting another", payload)
                    self._idle.remove(worker)
                    self._spawn_spare()

    # -- handing out

    @property
    def closed(self) -> bool:
        """The server is stopping: no simulation starts, running ones are being ended."""
        return self._closed

    @property
    def running(self) -> int:
        with self._lock:
            return len(self._busy)

    def holders(self) -> list[str]:
        with self._lock:
            return [who for _, who in self._busy.values()]

    def pids(self) -> dict[str, int | None]:
        """Who holds a worker → its process id (None for a Ray actor): what an operator (or a
        fault test) needs to find a simulation's process."""
        with self._lock:
            return {who: getattr(w, "pid", None) for w, who in self._busy.values()}

    def acquire(self, who: str, on_message: Callable[[SimWorker, str, Any], None],
                timeout_s: float = READY_TIMEOUT_S) -> SimWorker:
        """A ready worker for `who`, its messages going to on_message; AtCapacity if every
        slot is taken. Waits for the worker to be ready (the first one compiles the kernels)."""
        with self._lock:
            if self._closed:
                raise AtCapacity(0)
            if len(self._busy) >= self.cap:
                raise AtCapacity(self.cap)
            ready = [w for w in self._idle if w.ready.is_set()]
            worker = (ready or self._idle or [None])[0]
            if worker is None:
                worker = self._spawn(lambda *a: None)
            else:
                self._idle.remove(worker)
            self._busy[id(worker)] = (worker, who)
        if not worker.ready.wait(timeout_s) or not worker.alive:
            self._discard(worker)
            raise RuntimeError(f"a simulation worker did not start within {timeout_s:.0f} s")
        worker.on_message = on_message
        with self._lock:
            self._spawn_spare()
        return worker

    def release(self, worker: SimWorker, clean: bool = True) -> None:
        """Give a worker back: kept idle for the next simulation when clean (within cap + 1
        processes), else closed."""
        with self._lock:
            self._busy.pop(id(worker), None)
            keep = (clean and worker.alive and not self._closed
                    and len(self._busy) + len(self._idle) < self.cap + 1)
            if keep:
                worker.on_message = self._idle_message
                self._idle.append(worker)
        if not keep:
            threading.Thread(target=worker.close, daemon=True).start()
        with self._lock:
            self._spawn_spare()

    def _discard(self, worker: SimWorker) -> None:
        with self._lock:
            self._busy.pop(id(worker), None)
        worker.close(timeout_s=1.0)

    def wait_warm(self, timeout_s: float) -> bool:
        return self.warm.wait(timeout_s)

    def stats(self) -> dict:
        with self._lock:
            return {"running": len(self._busy), "cap": self.cap, "idle": len(self._idle),
                    "warm": self.warm.is_set(), "checked_at": time.time()}


@contextlib.contextmanager
def open_simulations(settings: "Settings") -> Iterator[Simulations]:
    """The server's pool for its lifetime, started: local processes, or with settings.cluster
    Ray actors on that cluster (connected for the block; the cap its CPUs unless
    max_simulations was set)."""
    with contextlib.ExitStack() as stack:
        if settings.cluster is None:
            sims = Simulations(settings.max_simulations)
        else:
            from paperviz.studies.executors import connect
            from webapp.workers.actor import RayWorker, cluster_cpus

            ray = stack.enter_context(connect(settings.cluster))
            cpus = cluster_cpus(ray)
            cap = settings.max_simulations if "max_simulations" in settings.model_fields_set else max(1, cpus)
            log.info("simulations run as Ray actors on %s (%d CPUs)", settings.cluster, cpus)
            sims = Simulations(cap, spawn=lambda on_message: RayWorker(ray, on_message))
        sims.start()
        try:
            yield sims
        finally:
            sims.close()
