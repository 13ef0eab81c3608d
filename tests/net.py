"""A real `paperviz serve` started by a test, and talking to it: a free loopback port, a
GET's JSON."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get_json(url: str, timeout_s: float = 10.0) -> dict:
    with urllib.request.urlopen(url, timeout=timeout_s) as r:
        return json.load(r)


class Server:
    """`paperviz serve` on a free loopback port over data_dir (its output in
    data_dir/server.log), ready: its health says ok. env: variables added to its environment."""

    def __init__(self, data_dir: Path, max_simulations: int | None = 2, extra: tuple[str, ...] = (),
                 env: dict[str, str] | None = None) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = data_dir / "server.log"
        data_dir.mkdir(parents=True, exist_ok=True)
        self.log = open(self.log_path, "w")
        cap = ("--max-simulations", str(max_simulations)) if max_simulations is not None else ()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "paperviz.cli", "serve", "--port", str(self.port), "--data-dir", str(data_dir),
             *cap, *extra], stdout=self.log, stderr=subprocess.STDOUT, cwd=ROOT, env={**os.environ, **(env or {})})
        end = time.monotonic() + 300
        while time.monotonic() < end:
            try:
                if get_json(self.url + "/api/health")["status"] == "ok":
                    return
            except OSError:
                pass
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited: {self.log_path.read_text()}")
            time.sleep(0.3)
        raise RuntimeError("the server did not become ready in 300 s")

    def live(self) -> dict:
        return get_json(self.url + "/api/live")

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()
