"""The server soaked: a classroom of websocket clients on /live and the API hammered at once.

    .venv/bin/python bench/soak.py                      # 600 s, readable lines
    .venv/bin/python bench/soak.py --seconds 180 --json # one JSON object, last line of stdout

It starts `paperviz serve` on 127.0.0.1 (a free port, a data folder of its own holding one
shipped sample) and for --seconds keeps up: --clients websocket clients on the live page
(viser's socket through the server's /live, as a browser speaks it: the first
--live-runners press Run in their tab and start again when a run ends, the others watch one
of those simulations), and loopback HTTP clients sending POST /api/runs (the slots the
live tabs leave; a 429 "every slot is busy" is an answer, not an error), session and run
listings, seeks (a camera frame and a series of the sample at random times) and uploads (the
sample, a valid 0.8 MB MCAP). Every client is bounded: at most --max-requests requests each,
each with a timeout, all stopped at the deadline.

Figures: `requests` and `errors_5xx` (and `errors_other`: timeouts, refused connections,
4xx other than the expected 429), `p95_ms` per endpoint, `rss_mb_start` (the server's
process tree, workers included, after --warmup-s) and `rss_mb_end` (at the end, before it
stops), `rss_growth` (their ratio − 1; target ≤ 0.10), `workers_leaked` (processes of the
server's tree still alive after it stopped), `files_leaked` (.partial, temporary and
upload files left in the data folder, and any file left in the server's own TMPDIR),
`runs_created` and `runs_complete` (each created run's result and log still served at the
end), `ws_scene_updates` (windows that moved the sheet, over all live clients),
`ws_watching_at_end` (watchers shown a simulation in the last seconds) and `ws_errors`
(clients whose socket failed).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import shutil
import statistics
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from serve import Client, get_json  # noqa: E402  (bench/serve.py: the live page's client)
from tests.net import Server  # noqa: E402  (on sys.path through bench/serve.py)

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sessions" / "one-handed-A5-vision.mcap"
RUN = {"scenario": "one-handed", "trigger": "vision", "paper": "paper-sim"}
TIMEOUT_S = 120.0  # a request: a run takes seconds, longer on a loaded machine
TARGET_RSS_GROWTH = 0.10
WATCH_RETRY_S = 5.0


# ---------------------------------------------------------------- the server's process tree

def _children() -> dict[int, list[int]]:
    out: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            ppid = int(stat[stat.rindex(")") + 2:].split()[1])
            out.setdefault(ppid, []).append(int(entry))
    return out


def tree(pid: int) -> list[int]:
    """pid and every process below it."""
    kids, out, todo = _children(), [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(kids.get(p, []))
    return out


def rss_mb(pids: list[int]) -> float:
    total = 0
    for p in pids:
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except OSError:
            continue
    return total / 1024.0


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


# ---------------------------------------------------------------- HTTP load

class Load:
    """Loopback HTTP clients, each a thread sending one kind of request until the deadline."""

    def __init__(self, base: str, sample_id: str, max_requests: int, seed: int) -> None:
        self.base = base
        self.sample_id = sample_id
        self.max_requests = max_requests
        self.rng = random.Random(seed)
        self.lock = threading.Lock()
        self.times: dict[str, list[float]] = {}
        self.errors_5xx: dict[str, int] = {}
        self.errors_other: dict[str, int] = {}
        self.busy = 0  # POST /api/runs answered 429: every slot taken
        self.run_ids: list[str] = []
        self.run_failures: list[str] = []
        self.sample_bytes = SAMPLE.read_bytes()

    def request(self, endpoint: str, method: str, path: str, body: bytes | None = None,
                headers: dict | None = None) -> tuple[int, bytes]:
        req = urllib.request.Request(self.base + path, data=body, method=method, headers=headers or {})
        t0 = time.monotonic()
        try:
            with urllib.request.urlopen(req, timeout=TIMEOUT_S) as r:
                status, data = r.status, r.read()
        except urllib.error.HTTPError as err:
            status, data = err.code, err.read()
        except (OSError, TimeoutError):
            status, data = 0, b""
        ms = (time.monotonic() - t0) * 1e3
        with self.lock:
            self.times.setdefault(endpoint, []).append(ms)
            if status >= 500:
                self.errors_5xx[endpoint] = self.errors_5xx.get(endpoint, 0) + 1
            elif status == 0 or (status >= 400 and not (endpoint == "POST /api/runs" and status == 429)):
                self.errors_other[endpoint] = self.errors_other.get(endpoint, 0) + 1
        return status, data

    def post_run(self) -> None:
        status, data = self.request("POST /api/runs", "POST", "/api/runs", json.dumps(RUN).encode(),
                                    {"Content-Type": "application/json"})
        with self.lock:
            if status == 201:
                self.run_ids.append(json.loads(data)["id"])
            elif status == 429:
                self.busy += 1
            else:
                self.run_failures.append(f"{status} {data[:200]!r}")
        if status == 429:
            time.sleep(1.0)  # Retry-After is 5 s; a runner tries a little sooner to keep the slot busy

    def listing(self) -> None:
        self.request("GET /api/sessions", "GET", "/api/sessions")
        self.request("GET /api/runs", "GET", "/api/runs")

    def seek(self) -> None:
        t = self.rng.uniform(0.0, 2.5)
        self.request("GET /api/sessions/{id}/frame", "GET", f"/api/sessions/{self.sample_id}/frame?t={t:.3f}")
        self.request("GET /api/sessions/{id}/series", "GET",
                     f"/api/sessions/{self.sample_id}/series?topic=/vision/curvature&start={t:.3f}&end={t + 0.5:.3f}")

    def upload(self) -> None:
        boundary = "paperviz-soak-boundary"
        body = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"soak.mcap\"\r\n"
                "Content-Type: application/octet-stream\r\n\r\n").encode() + self.sample_bytes + \
            f"\r\n--{boundary}--\r\n".encode()
        self.request("POST /api/sessions", "POST", "/api/sessions", body,
                     {"Content-Type": f"multipart/form-data; boundary={boundary}"})

    def worker(self, action, deadline: float, pause_s: float) -> None:
        for _ in range(self.max_requests):
            if time.monotonic() >= deadline:
                return
            action()
            time.sleep(pause_s)

    def p95_ms(self) -> dict[str, float]:
        out = {}
        for endpoint, ms in sorted(self.times.items()):
            ms = sorted(ms)
            out[endpoint] = round(ms[min(len(ms) - 1, int(0.95 * len(ms)))], 1)
        return out


# ---------------------------------------------------------------- the live clients

class SoakClient(Client):
    """bench/serve.py's live client, remembering its tab's last status line and how many runs
    it started."""

    def __init__(self, index: int, url: str) -> None:
        super().__init__(index, url)
        self.status = ""
        self.runs_started = 0

    async def press(self, label: str) -> None:
        self.runs_started += label == "Run"
        await super().press(label)

    def _learn(self, m: dict, now: float) -> None:
        super()._learn(m, now)
        if m.get("type") == "GuiUpdateMessage" and m["uuid"] == self.status_uuid:
            self.status = (m.get("updates") or {}).get("_markdown", self.status)


async def live_clients(base: str, n: int, runners: int, deadline: float) -> dict:
    ws_url = base.replace("http://", "ws://") + "/live"
    clients = [SoakClient(i, ws_url) for i in range(n)]
    errors = 0
    for c in clients:
        await c.connect()
    await asyncio.gather(*(c.listen(time.monotonic() + 3.0) for c in clients))  # the GUI arrives
    for c in clients[:runners]:
        await c.press("Run")
    await asyncio.gather(*(c.listen(time.monotonic() + 3.0) for c in clients))
    for i, c in enumerate(clients[runners:]):
        if c.watch_options and c.watch_options[0] != "(none)":
            await c.choose("Running", c.watch_options[i % len(c.watch_options)])
            await c.press("Watch")

    async def keep(c: Client) -> None:
        """Listen to the end; a tab shown no simulation for a few seconds asks again: a runner
        presses Run (its run was refused, or its worker went), a watcher Watch (it asked
        before a simulation had started, or the one it watched stopped)."""
        nonlocal errors
        try:
            while time.monotonic() < deadline:
                shown = len(c.sim_times)
                await c.listen(min(deadline, time.monotonic() + WATCH_RETRY_S), restart=c.index < runners)
                if c.index < runners:
                    await c.restart_when_done()  # a run that ended as the last window came
                if len(c.sim_times) > shown:
                    continue
                if c.index < runners:  # a runner whose Run was refused (or whose worker went): Run again
                    if "are running" in c.status or "stopped" in c.status:
                        await c.press("Run")
                elif c.watch_options[:1] not in ((), ("(none)",)):
                    await c.choose("Running", c.watch_options[c.index % len(c.watch_options)])
                    await c.press("Watch")
        except Exception:  # noqa: BLE001 - a socket the server dropped: counted
            errors += 1

    await asyncio.gather(*(keep(c) for c in clients))
    watching = sum(1 for c in clients[runners:] if c.sim_times and c.sim_times[-1][0] > deadline - WATCH_RETRY_S)
    messages = sum(len(c.updates) for c in clients)
    tabs = (await asyncio.to_thread(get_json, base + "/api/live"))["tabs"]  # the server's view of them
    for c in clients:
        await c.ws.close()
    return {"ws_errors": errors, "ws_scene_updates": messages, "ws_watching_at_end": watching,
            "tabs_running_at_end": sum(t["running"] for t in tabs),
            "tabs_watching_at_end": sum(t["watching"] is not None for t in tabs),
            "live_runs_started": sum(c.runs_started for c in clients[:runners]),
            "runner_status_at_end": [c.status[:160] for c in clients[:runners]],
            "ws_bytes_per_client": round(statistics.median(c.bytes for c in clients))}


# ---------------------------------------------------------------- the soak

def leftover_files(data: Path, tmp: Path) -> list[str]:
    """Half-written files in the data folder (partial logs, temporary results and uploads)
    and anything in the server's own temporary folder."""
    out = [str(p.relative_to(data.parent)) for p in data.rglob("*")
           if p.is_file() and (p.name.endswith((".partial", ".tmp")) or p.name.startswith("."))]
    out += [str(p.relative_to(tmp.parent)) for p in tmp.rglob("*") if p.is_file()]
    return sorted(out)


def soak(seconds: float, n_clients: int, live_runners: int, cap: int, warmup_s: float, max_requests: int,
         seed: int) -> dict:
    root = Path(tempfile.mkdtemp(prefix="paperviz-soak-"))
    data, tmp = root / "data", root / "tmp"  # the server's TMPDIR: its temporary files, and only its, land there
    data.mkdir()
    tmp.mkdir()
    shutil.copy(SAMPLE, data / SAMPLE.name)
    served = Server(data, max_simulations=cap, extra=("--host", "127.0.0.1"), env={"TMPDIR": str(tmp)})
    base, server = served.url, served.proc
    seen: set[int] = set()  # every process the server's tree had (its workers come and go)
    try:
        started = time.monotonic()
        deadline = started + seconds
        load = Load(base, SAMPLE.stem, max_requests, seed)
        api_runners = max(0, cap - live_runners)
        plan = [(load.post_run, 0.2)] * max(1, api_runners) + [(load.listing, 0.5)] * 2 + \
            [(load.seek, 0.2)] * 2 + [(load.upload, 5.0)]
        threads = [threading.Thread(target=load.worker, args=(a, deadline, p), daemon=True) for a, p in plan]
        for t in threads:
            t.start()
        rss: dict[str, float] = {}

        def sample_rss() -> None:
            while time.monotonic() < deadline:
                pids = tree(server.pid)
                seen.update(pids)
                if "start" not in rss and time.monotonic() - started >= warmup_s:
                    rss["start"] = rss_mb(pids)
                time.sleep(1.0)

        sampler = threading.Thread(target=sample_rss, daemon=True)
        sampler.start()
        live = asyncio.run(live_clients(base, n_clients, live_runners, deadline))
        for t in threads:
            t.join(TIMEOUT_S)
        sampler.join(5)
        pids = tree(server.pid)
        seen.update(pids)
        rss["end"] = rss_mb(pids)
        complete = 0
        for run_id in load.run_ids:
            ok = load.request("GET /api/runs/{id}", "GET", f"/api/runs/{run_id}")[0] == 200
            ok &= load.request("GET /api/runs/{id}/log.mcap", "GET", f"/api/runs/{run_id}/log.mcap")[0] == 200
            complete += ok
    finally:
        served.stop(wait_s=30)
    time.sleep(1.0)
    leaked = sorted(p for p in seen if p != server.pid and alive(p))
    files = leftover_files(data, tmp)
    server_log = (data / "server.log").read_text()
    shutil.rmtree(root, ignore_errors=True)
    start_mb = rss.get("start", rss["end"])
    return {
        "seconds": seconds,
        "clients": n_clients,
        "live_runners": live_runners,
        "cap": cap,
        "requests": sum(len(v) for v in load.times.values()),
        "requests_per_endpoint": {k: len(v) for k, v in sorted(load.times.items())},
        "errors_5xx": sum(load.errors_5xx.values()),
        "errors_5xx_per_endpoint": load.errors_5xx,
        "errors_other": load.errors_other,
        "runs_busy_429": load.busy,
        "run_failures": load.run_failures[:5],
        "p95_ms": load.p95_ms(),
        "rss_mb_start": round(start_mb, 1),
        "rss_mb_end": round(rss["end"], 1),
        "rss_growth": round(rss["end"] / start_mb - 1.0, 3) if start_mb else None,
        "workers_leaked": len(leaked),
        "files_leaked": len(files),
        "files_leaked_names": files[:10],
        "runs_created": len(load.run_ids),
        "runs_complete": complete,
        "server_tracebacks": server_log.count("Traceback"),
        "server_errors": [line for line in server_log.splitlines() if "ERROR" in line or "Error" in line][:5],
        **live,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--clients", type=int, default=30, help="websocket clients on the live page")
    parser.add_argument("--live-runners", type=int, default=1, help="of them, tabs that run simulations")
    parser.add_argument("--max-simulations", type=int, default=2, help="the server's cap (live tabs and API runs)")
    parser.add_argument("--warmup-s", type=float, default=30.0, help="RSS start is taken this long after the start")
    parser.add_argument("--max-requests", type=int, default=100_000, help="requests per HTTP client at most")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    out = soak(args.seconds, args.clients, min(args.live_runners, args.max_simulations), args.max_simulations,
               args.warmup_s, args.max_requests, args.seed)
    if args.json:
        print(json.dumps(out))
        return
    print(f"  {out['seconds']:.0f} s, {out['clients']} live clients ({out['live_runners']} running), "
          f"cap {out['cap']}: {out['requests']} requests, {out['errors_5xx']} 5xx, other errors {out['errors_other']}")
    for endpoint, ms in out["p95_ms"].items():
        print(f"  p95 {endpoint}: {ms} ms ({out['requests_per_endpoint'][endpoint]} requests)")
    print(f"  server RSS {out['rss_mb_start']} MB after warm-up → {out['rss_mb_end']} MB at the end "
          f"({out['rss_growth']:+.1%}; target ≤ {TARGET_RSS_GROWTH:.0%})")
    print(f"  workers leaked {out['workers_leaked']}, files leaked {out['files_leaked']} {out['files_leaked_names']}")
    print(f"  runs: {out['runs_created']} created, {out['runs_complete']} with result and log at the end; "
          f"{out['runs_busy_429']} answered 429")
    print(f"  live: {out['ws_scene_updates']} scene updates received, {out['ws_watching_at_end']} watchers "
          f"shown a simulation at the end, {out['ws_errors']} sockets failed")


if __name__ == "__main__":
    main()
