"""The live demo under a classroom: N websocket clients on the scene while simulations run.

    .venv/bin/python bench/serve.py                 # readable lines
    .venv/bin/python bench/serve.py --json          # one JSON object, last line of stdout
    .venv/bin/python bench/serve.py --clients 10 --seconds 20

It starts `paperviz serve` (2 simulation slots), connects the clients to /live as a browser
does (viser's websocket, through the server's one port), lets the first ones press Run
(up to the cap, at 1× speed; a run that ends is started again), the others watch those
simulations, and counts for every client the scene updates it received in each second a
simulation played (windows that move the sheet), the camera images, the bytes per second,
and each simulation's real-time factor (the sim time it showed against the wall time).
`updates_per_s_min` is the lowest client's rate (its median over those seconds),
`updates_per_s_median` the median client's, `updates_worst_second` the fewest any client got
in one second. Targets: ≥ 30 scene updates/s to every client, each simulation at its speed.
The clients run on the same 2 cores as the server and the simulations (a classroom's
browsers would not): they decode only what they must read.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import re
import statistics
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import msgspec
import viser
import websockets
import zstandard
from viser import _messages as vm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.net import Server  # noqa: E402  (the one way a real server is started, tests and benchmarks)

TARGET_UPDATES_PER_S = 30.0
TARGET_IMAGES_PER_S = 15.0
SHEET = b"/sheet/band"
STATUS_TIME = re.compile(r"t = ([\d.]+) s")


def encode(message: vm.Message) -> bytes:
    return msgspec.msgpack.encode(message.as_serializable_dict())


_ZSTD = zstandard.ZstdDecompressor()


def inner(frame: bytes) -> bytes:
    """The msgpack part of one window the server sent (zstd-compressed after two sizes)."""
    size = int.from_bytes(frame[8:16], "little")
    return _ZSTD.decompress(frame[16:16 + size])


def decode(frame: bytes) -> list[dict]:
    """The messages of one window the server sent."""
    return msgspec.msgpack.decode(inner(frame))["messages"]


CAMERA = vm.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.4, 0.2), fov=0.9, near=0.01, far=100.0,
                                image_height=800, image_width=1200, look_at=(0.0, 0.0, 0.0),
                                up_direction=(0.0, 0.0, 1.0))


class Client:
    def __init__(self, index: int, url: str) -> None:
        self.index = index
        self.url = url
        self.buttons: dict[str, str] = {}  # label → uuid
        self.dropdowns: dict[str, str] = {}
        self.sliders: dict[str, str] = {}
        self.image_uuid: str | None = None
        self.images: list[float] = []  # wall times of camera images received
        self.watch_options: tuple[str, ...] = ()
        self.status_uuid: str | None = None
        self.updates: list[float] = []  # wall times of windows that moved the sheet
        self.bytes = 0
        self.sim_times: list[tuple[float, float]] = []  # (wall, sim time shown)
        self.done_seen = False
        self.ws = None

    async def connect(self) -> None:
        self.ws = await websockets.connect(self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                                           compression=None)
        await self.ws.send(encode(CAMERA))  # a browser's first message: the viewer is there

    async def press(self, label: str) -> None:
        await self.ws.send(encode(vm.GuiUpdateMessage(self.buttons[label], {"value": True})))

    async def slide(self, label: str, value: float) -> None:
        await self.ws.send(encode(vm.GuiUpdateMessage(self.sliders[label], {"value": value})))

    async def choose(self, label: str, value: str) -> None:
        await self.ws.send(encode(vm.GuiUpdateMessage(self.dropdowns[label], {"value": value})))

    async def restart_when_done(self) -> None:
        """A runner starts again as soon as its run ended, so simulations keep running."""
        if self.done_seen:
            self.done_seen = False
            await self.press("Run")

    async def listen(self, until: float, restart: bool = False) -> None:
        while time.monotonic() < until:
            try:
                frame = await asyncio.wait_for(self.ws.recv(), timeout=max(0.01, until - time.monotonic()))
            except asyncio.TimeoutError:
                break
            now = time.monotonic()
            self.bytes += len(frame)
            if not isinstance(frame, bytes):
                continue
            # This client shares the 2 cores with the server and the simulations: it decodes
            # a window only when it holds something it must read, and counts the rest by name.
            raw = inner(frame)
            if SHEET in raw and b"vertices" in raw:
                self.updates.append(now)  # a window that moved the sheet
            if not self.learned or any(u in raw for u in self._watched()):
                for m in msgspec.msgpack.decode(raw)["messages"]:
                    self._learn(m, now)
            if restart:
                await self.restart_when_done()

    @property
    def learned(self) -> bool:
        return bool(self.buttons and self.status_uuid and self.image_uuid and self.dropdowns.get("Running"))

    def _watched(self) -> tuple[bytes, ...]:
        return tuple(u.encode() for u in (self.status_uuid, self.image_uuid, self.dropdowns.get("Running")) if u)

    def _learn(self, m: dict, now: float) -> None:
        kind = m.get("type")
        props = m.get("props") or {}
        if kind == "GuiButtonMessage":
            self.buttons[props.get("label")] = m["uuid"]
        elif kind == "GuiSliderMessage":
            self.sliders[props.get("label")] = m["uuid"]
        elif kind == "GuiImageMessage":
            self.image_uuid = m["uuid"]
        elif kind == "GuiDropdownMessage":
            self.dropdowns[props.get("label")] = m["uuid"]
            if props.get("label") == "Running":
                self.watch_options = tuple(props.get("options") or ())
        elif kind == "GuiMarkdownMessage" and self.status_uuid is None:
            text = props.get("_markdown", "")  # viser's wire name of a markdown's content
            if "green button" in text and "paperviz · live" not in text:
                self.status_uuid = m["uuid"]
        elif kind == "GuiUpdateMessage":
            updates = m.get("updates") or {}
            if m["uuid"] == self.image_uuid and "_data" in updates:
                self.images.append(now)
            if m["uuid"] == self.status_uuid and "_markdown" in updates:
                text = updates["_markdown"]
                hit = STATUS_TIME.search(text)
                if hit:
                    self.sim_times.append((now, float(hit.group(1))))
                if text.startswith(("**Success**", "**Failure")):
                    self.done_seen = True
            if m["uuid"] == self.dropdowns.get("Running") and "options" in updates:
                self.watch_options = tuple(updates["options"])

    def segments(self) -> list[tuple[float, float]]:
        """(first, last) wall times of each run this client watched play (sim time rising)."""
        out: list[list[float]] = []
        prev = None
        for wall, sim in self.sim_times:
            if prev is not None and sim > prev and out:
                out[-1][1] = wall
            else:
                out.append([wall, wall])
            prev = sim
        return [(a, b) for a, b in out if b > a]

    def rates(self, start: float, end: float, times: list[float] | None = None) -> list[int]:
        """Scene updates (or other events at `times`) in each whole second of [start, end)
        during which a simulation this client shows was playing (the gap while a finished run
        restarts does not count)."""
        times = self.updates if times is None else times
        counts = []
        for k in range(int(end - start)):
            a, b = start + k, start + k + 1
            if any(s0 <= a and b <= s1 for s0, s1 in self.segments()):
                counts.append(sum(1 for t in times if a <= t < b))
        return counts

    def rtf(self) -> float | None:
        """Sim time shown per wall second, over the runs this client played (each from its
        first shown frame to its last)."""
        sim = wall = 0.0
        for s0, s1 in self.segments():
            inside = [(w, t) for w, t in self.sim_times if s0 <= w <= s1]
            sim += inside[-1][1] - inside[0][1]
            wall += inside[-1][0] - inside[0][0]
        return sim / wall if wall > 0.5 else None


def get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=5) as r:
        return json.load(r)


@contextlib.contextmanager
def served(data: Path, max_simulations: int):
    """`paperviz serve` over data, ready (kernels warm), on the port it bound itself
    (tests/net.py's Server): yields its base URL; stopped after, with the server's own errors
    shown on stderr."""
    server = Server(Path(data), max_simulations=max_simulations)
    log_path = server.log_path
    try:
        yield server.url
    finally:
        server.stop()
        text = log_path.read_text()
        if "Traceback" in text or "ERROR" in text:  # the server's own complaints, shown with the figures
            print("server log:\n" + text[text.find("ERROR"):][:3000], file=sys.stderr)


async def measure(base: str, ws_url: str, n_clients: int, seconds: float, cap: int) -> dict:
    clients = [Client(i, ws_url) for i in range(n_clients)]
    for c in clients:
        await c.connect()
    await asyncio.gather(*(c.listen(time.monotonic() + 3.0) for c in clients))  # the GUI arrives
    runners, watchers = clients[:cap], clients[cap:]
    for c in runners:
        await c.slide("Speed ×", 1.0)
        await c.press("Run")
    await asyncio.gather(*(c.listen(time.monotonic() + 3.0) for c in clients))
    for i, c in enumerate(watchers):
        if c.watch_options and c.watch_options[0] != "(none)":
            await c.choose("Running", c.watch_options[i % len(c.watch_options)])
            await c.press("Watch")
    start = time.monotonic() + 1.0
    end = start + seconds
    stats_during = []

    async def sample_stats() -> None:
        while time.monotonic() < end:
            stats_during.append(await asyncio.to_thread(get_json, base + "/api/live"))
            await asyncio.sleep(1.0)

    await asyncio.gather(sample_stats(), *(c.listen(end, restart=c in runners) for c in clients))
    per_client = [c.rates(start, end) for c in clients]
    images = [c.rates(start, end, c.images) for c in clients]
    # Each client's rate: its median over the seconds a simulation played for it; the worst
    # single second of any client is reported too (a pause of the whole machine shows there).
    per_s = [statistics.median(r) if r else 0.0 for r in per_client]
    worst_second = min((min(r) for r in per_client if r), default=0)
    rtfs = [x for x in (c.rtf() for c in runners) if x is not None]
    for c in clients:
        await c.ws.close()
    return {
        "clients": n_clients,
        "simulations": cap,
        "updates_per_s_min": min(per_s) if per_s else 0.0,
        "updates_per_s_median": statistics.median(per_s) if per_s else 0.0,
        "updates_worst_second": worst_second,
        "images_per_s_min": min((statistics.median(r) for r in images if r), default=0),
        "images_per_s_median": statistics.median([statistics.median(r) for r in images if r] or [0]),
        "sim_rtf": round(min(rtfs), 3) if rtfs else None,
        "sim_rtf_each": [round(x, 3) for x in rtfs],
        "bytes_per_s_per_client": round(statistics.median(c.bytes for c in clients) / (end - start + 7.0)),
        "watching": sum(1 for t in (stats_during[-1]["tabs"] if stats_during else []) if t["watching"] is not None),
        "target_updates_per_s": TARGET_UPDATES_PER_S,
        "target_images_per_s": TARGET_IMAGES_PER_S,
        "seconds": seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--clients", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=20.0, help="measured window (runs restart as they end)")
    args = parser.parse_args()
    cap = 2
    with tempfile.TemporaryDirectory() as data, served(Path(data), cap) as base:
        ws = base.replace("http://", "ws://") + "/live"
        out = asyncio.run(measure(base, ws, args.clients, args.seconds, cap))
    if args.json:
        print(json.dumps(out))
        return
    print(f"  {out['clients']} clients, {out['simulations']} simulations at 1×, {out['watching']} tabs watching")
    print(f"  scene updates/s per client (each client's median second): lowest client {out['updates_per_s_min']}, "
          f"median client {out['updates_per_s_median']} (target ≥ {TARGET_UPDATES_PER_S:.0f}); worst single second "
          f"{out['updates_worst_second']}")
    print(f"  camera images/s per client: min {out['images_per_s_min']}, median {out['images_per_s_median']} "
          f"(target ≥ {TARGET_IMAGES_PER_S:.0f})")
    print(f"  simulation real-time factor at 1×: {out['sim_rtf']} (each: {out['sim_rtf_each']})")
    print(f"  bytes/s per client: {out['bytes_per_s_per_client']:,}")


if __name__ == "__main__":
    main()
