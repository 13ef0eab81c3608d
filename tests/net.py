"""A real `paperviz serve` started by a test or a benchmark, and talking to it: a GET's JSON.

The one place that starts a served server: it binds port 0 itself (`--port 0`) and reports
the port it got in a file (`--port-file`, docs/cli.md), so no port is picked, freed and raced for.
A port where nothing answers (for an address that must be unreachable) is held, not freed.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def refused_port() -> Iterator[int]:
    """A loopback port held (bound, never listening) for the block: a connection to it is
    refused, and nothing else can take it meanwhile."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        yield s.getsockname()[1]


def get_json(url: str, timeout_s: float = 10.0) -> dict:
    with urllib.request.urlopen(url, timeout=timeout_s) as r:
        return json.load(r)


class Server:
    """`paperviz serve` on a loopback port the system chose, over data_dir (its output in
    log_path, default data_dir/server.log), ready: its health says ok within timeout_s.
    extra: more flags; env: variables added to its environment. Also a context manager."""

    def __init__(self, data_dir: Path, max_simulations: int | None = 2, extra: tuple[str, ...] = (),
                 env: dict[str, str] | None = None, log_path: Path | None = None, timeout_s: float = 300.0) -> None:
        data_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_path or data_dir / "server.log"
        port_file = self.log_path.with_name("server.port")
        port_file.unlink(missing_ok=True)
        self.port: int | None = None
        self.url = ""
        self.log = open(self.log_path, "w")
        cap = ("--max-simulations", str(max_simulations)) if max_simulations is not None else ()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "paperviz.cli", "serve", "--port", "0", "--port-file", str(port_file),
             "--data-dir", str(data_dir), *cap, *extra], stdout=self.log, stderr=subprocess.STDOUT, cwd=ROOT,
            env={**os.environ, **(env or {})})
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.port is None and port_file.exists():  # written whole, once bound
                self.port = int(port_file.read_text())
                self.url = f"http://127.0.0.1:{self.port}"
            if self.port is not None:
                try:
                    if get_json(self.url + "/api/health")["status"] == "ok":
                        return
                except (OSError, ValueError):
                    pass
            if self.proc.poll() is not None:
                self.stop()
                raise RuntimeError(f"the server exited: {self.log_path.read_text()}")
            time.sleep(0.3)
        self.stop()
        raise RuntimeError(f"the server did not become ready in {timeout_s:.0f} s: {self.log_path.read_text()[-2000:]}")

    def live(self) -> dict:
        return get_json(self.url + "/api/live")

    def stop(self, wait_s: float = 15.0) -> None:
        """SIGTERM, then SIGKILL after wait_s."""
        self.proc.terminate()
        try:
            self.proc.wait(wait_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.log.close()

    def __enter__(self) -> Server:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
