"""Where the studies' trials run (an experiment's, a window scan's, a fit's): on local
processes, or as Ray tasks on a cluster; `connect` also gives the web app's live
simulations their cluster (webapp/workers/actor.py runs them as Ray actors).

A cluster is named by a string, from a command's `--cluster` or the `PAPERVIZ_CLUSTER`
environment variable (the flag wins):

- `ray://HOST:PORT`: a running Ray cluster's client server (`ray start --head` listens on
  port 10001 for clients);
- `auto`: the Ray cluster this machine is part of (`ray start` was run here);
- `local` or `local:N`: a fresh Ray instance on this machine with N CPUs (default every
  core), shut down afterwards; for tests and benchmarks.

No cluster: a local `ProcessPoolExecutor`. `open_executor` always yields a
`concurrent.futures.Executor`; with `workers=1` (and no cluster) it is an inline one that
runs each call in `submit`, in this process. Ray is imported only on the cluster path, so
`import paperviz` and the CLI work without it (`pip install 'paperviz[cluster]'` adds it).

What runs on a cluster must be importable there: every worker machine needs paperviz
installed (the same version), and a task's function and arguments are pickled. Results
come back in submission order (`Executor.map`), so a sweep gives the same figures on a
cluster as locally for the same seed.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import os
import re
import signal
import socket
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from types import ModuleType
from typing import Any

from paperviz.errors import PaperVizError

ENV_VAR = "PAPERVIZ_CLUSTER"
# ray://HOST:PORT (a host name, IPv4 or [IPv6]); auto; local or local:N.
_RAY_URL = re.compile(r"^ray://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.\-]+):(?P<port>[0-9]{1,5})$")
_LOCAL = re.compile(r"^local(?::(?P<n>[0-9]+))?$")
FORMS = "'ray://HOST:PORT', 'auto', 'local' or 'local:N'"


class ClusterError(PaperVizError):
    """A cluster that cannot be used: what was asked for, and why not."""


class ClusterAddressError(ClusterError, ValueError):
    """A cluster address that is not one of the accepted forms."""

    def __init__(self, address: str, reason: str = "") -> None:
        self.address = address
        super().__init__(f"invalid cluster {address!r}: must be {FORMS}" + (f" ({reason})" if reason else ""))


class RayNotInstalled(ClusterError):
    """A cluster was asked for but Ray is not importable."""

    def __init__(self, address: str, cause: BaseException | None = None) -> None:
        self.address = address
        why = f": {cause}" if cause else ""
        super().__init__(f"cluster {address!r} needs Ray, which is not installed{why}; "
                         "install paperviz[cluster] (pip install 'paperviz[cluster]')")


class ClusterUnreachable(ClusterError):
    """Ray is installed but the cluster at the address did not answer."""

    def __init__(self, address: str, cause: BaseException) -> None:
        self.address = address
        self.cause = cause
        hint = ("start one with `ray start --head` on this machine" if address == "auto"
                else "check that `ray start --head` runs there and the port is open")
        super().__init__(f"cannot reach the Ray cluster {address!r}: {type(cause).__name__}: {cause}; {hint}")


def resolve_cluster(cluster: str | None) -> str | None:
    """The cluster to use: `cluster` if given, else $PAPERVIZ_CLUSTER; None for local
    processes (also for an empty string). Checks the form, not whether it answers."""
    value = cluster if cluster is not None else os.environ.get(ENV_VAR)
    if value is None or not value.strip():
        return None
    value = value.strip()
    if value == "auto" or _RAY_URL.match(value):
        if value != "auto" and not 0 < int(_RAY_URL.match(value)["port"]) < 65536:
            raise ClusterAddressError(value, "the port must be 1–65535")
        return value
    m = _LOCAL.match(value)
    if m:
        if m["n"] is not None and int(m["n"]) < 1:
            raise ClusterAddressError(value, "N must be ≥ 1")
        return value
    raise ClusterAddressError(value)


def _import_ray() -> ModuleType:
    import ray  # noqa: PLC0415  (optional: only on the cluster path)

    return ray


class InlineExecutor(Executor):
    """An Executor that runs each call in `submit`, here: one worker, no pickling."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001  (delivered through the future, as a pool would)
            future.set_exception(e)
        return future

    def map(self, fn: Callable[..., Any], *iterables: Any, timeout: float | None = None,
            chunksize: int = 1, **_: Any) -> Iterator[Any]:
        """Lazily, one call per item asked for (Executor.map would run them all first)."""
        return map(fn, *iterables)


def local_executor(workers: int | None = None) -> Executor:
    """workers processes (default every core); 1 → an InlineExecutor."""
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise ClusterError(f"workers={workers!r}: must be ≥ 1")
    return InlineExecutor() if n == 1 else ProcessPoolExecutor(max_workers=n)


def _call(fn: Callable[..., Any], args: tuple, kwargs: dict) -> Any:
    return fn(*args, **kwargs)


class RayExecutor(Executor):
    """concurrent.futures on Ray: each `submit` is a Ray task of one CPU, its future a real
    `concurrent.futures.Future` (ObjectRef.future()); `map` keeps the submission order.
    Made by `open_executor`, which connects to Ray first and disconnects after."""

    def __init__(self, ray: ModuleType, address: str, *, num_cpus_per_task: float = 1.0) -> None:
        self.ray = ray
        self.address = address
        self._remote = ray.remote(num_cpus=num_cpus_per_task, max_retries=0)(_call)
        self._refs: dict[int, Any] = {}  # the tasks not finished yet (a finished one's result is not pinned)
        self._lock = threading.Lock()
        self._ids = itertools.count()
        self._closed = False

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        if self._closed:
            raise RuntimeError("cannot submit to a shut-down RayExecutor")
        ref = self._remote.remote(fn, args, kwargs)
        key = next(self._ids)
        with self._lock:
            self._refs[key] = ref
        future = ref.future()
        future.add_done_callback(lambda _, key=key: self._forget(key))
        # A task's failure arrives as RayTaskError wrapping the original; unwrap it so a
        # caller sees the same exception as from a local pool.
        return _unwrapped(future, self.ray)

    def _forget(self, key: int) -> None:
        with self._lock:
            self._refs.pop(key, None)

    def cpus(self) -> int:
        """The cluster's CPUs (all nodes), as Ray counts them."""
        return int(self.ray.cluster_resources().get("CPU", 0))

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._closed = True
        with self._lock:
            refs, self._refs = list(self._refs.values()), {}
        if cancel_futures:
            for ref in refs:
                with contextlib.suppress(Exception):
                    self.ray.cancel(ref)
        elif wait and refs:
            with contextlib.suppress(Exception):
                self.ray.wait(refs, num_returns=len(refs))


def _unwrapped(future: Future, ray: ModuleType) -> Future:
    out: Future = Future()

    def done(f: Future) -> None:
        if f.cancelled():
            out.cancel()
            out.set_running_or_notify_cancel()
            return
        e = f.exception()
        if e is None:
            out.set_result(f.result())
            return
        cause = e
        task_error = getattr(ray.exceptions, "RayTaskError", None)
        if task_error is not None and isinstance(e, task_error):
            with contextlib.suppress(Exception):
                cause = e.as_instanceof_cause()
            inner = getattr(e, "cause", None)
            if isinstance(inner, BaseException):
                cause = inner
        out.set_exception(cause)

    out.set_running_or_notify_cancel()
    future.add_done_callback(done)
    return out


def _probe(address: str, host: str, port: int, timeout_s: float = 5.0) -> None:
    """Fail in seconds, not after Ray Client's 30 s of retries, when nothing listens there."""
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as e:
        raise ClusterUnreachable(address, e) from e


def check_cluster(cluster: str, *, import_ray: Callable[[], ModuleType] = _import_ray) -> ModuleType:
    """Ray, if `cluster` could be used, without connecting: its form, Ray importable, and for
    ray://HOST:PORT something listening there (a server checks this before it starts)."""
    address = resolve_cluster(cluster) or ""
    if not address:
        raise ClusterAddressError(address, "empty")
    try:
        ray = import_ray()
    except ImportError as e:
        raise RayNotInstalled(address, e) from e
    url = _RAY_URL.match(address)
    if url:
        _probe(address, url["host"].strip("[]"), int(url["port"]))
    return ray


@contextlib.contextmanager
def connect(cluster: str, *, import_ray: Callable[[], ModuleType] = _import_ray) -> Iterator[ModuleType]:
    """Ray, connected to `cluster` (a resolve_cluster form) for the block; disconnected after
    unless it was connected already (then that connection is used and left as it was)."""
    ray = check_cluster(cluster, import_ray=import_ray)
    cluster = resolve_cluster(cluster) or ""
    url = _RAY_URL.match(cluster)
    if ray.is_initialized():
        yield ray
        return
    m = _LOCAL.match(cluster)
    if m:  # address="local": a new instance even when `ray start` runs on this machine
        kwargs: dict[str, Any] = {"address": "local", "num_cpus": int(m["n"]) if m["n"] else (os.cpu_count() or 1),
                                  "include_dashboard": False, "log_to_driver": False, "logging_level": "WARNING"}
    elif url:  # Ray Client: what else ray.init is given would be passed to the cluster's own
        kwargs = {"address": cluster}
        logging.getLogger("ray.client_builder").setLevel(logging.WARNING)  # its INFO line names ray.init kwargs
    else:
        kwargs = {"address": cluster, "log_to_driver": False, "logging_level": "WARNING"}
    # ray.init replaces SIGTERM's handler with a bare sys.exit; one already set (a server's
    # graceful shutdown) is put back, the default is left to Ray's (which still cleans up).
    before = signal.getsignal(signal.SIGTERM) if threading.current_thread() is threading.main_thread() else None
    try:
        ray.init(**kwargs)
    except Exception as e:  # noqa: BLE001  (ConnectionError, RuntimeError, …: Ray raises several kinds)
        raise ClusterUnreachable(cluster, e) from e
    finally:
        if before not in (None, signal.SIG_DFL):
            signal.signal(signal.SIGTERM, before)
    try:
        yield ray
    finally:
        ray.shutdown()


@contextlib.contextmanager
def open_executor(cluster: str | None = None, workers: int | None = None, *,
                  import_ray: Callable[[], ModuleType] = _import_ray) -> Iterator[Executor]:
    """An Executor for a study's trials, for the block.

    cluster: see the module docstring; None → $PAPERVIZ_CLUSTER; still none → local
    processes. workers: local processes (default every core; 1 → an InlineExecutor in
    this process); ignored on a cluster, where Ray places one task per CPU.
    import_ray: how Ray is imported (tests inject a failing one).
    Raises ClusterAddressError, RayNotInstalled, ClusterUnreachable."""
    address = resolve_cluster(cluster)
    if address is None:
        with local_executor(workers) as pool:
            yield pool
        return
    with connect(address, import_ray=import_ray) as ray:
        executor = RayExecutor(ray, address)
        try:
            yield executor
        finally:
            executor.shutdown(wait=False, cancel_futures=True)
