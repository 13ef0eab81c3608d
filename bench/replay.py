"""The replay page on a long recording: how soon a seek shows, and how long a listing takes.

    .venv/bin/python bench/replay.py            # readable lines
    .venv/bin/python bench/replay.py --json     # one JSON object, last line of stdout
    .venv/bin/python bench/replay.py --mb 20    # a shorter recording

It builds a ~100 MB recording (bench/log.py's way: one trial replayed back to back), serves
it with `paperviz serve` among 200 copies of a shipped sample, opens the replay page on it
with a websocket client (as a browser does), and times:
- seek: from moving the timeline to a new time until the page has received both the camera
  frame and the plots of that time (random times across the recording);
- scrub: the same for successive seeks 20 ms apart (a slider dragged);
- list: GET /api/sessions over the 201 sessions, the first time (every summary read) and
  again (from the summary cache);
- open: from the page's connection until it shows the long recording (its traces read whole).
Targets: seek ≤ 100 ms, scrub ≤ 30 ms, list ≤ 500 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import shutil
import statistics
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import msgspec
from viser import _messages as vm

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from log import build_log  # noqa: E402  (bench/log.py: the long recording)
from serve import Client, served  # noqa: E402  (bench/serve.py: a websocket client)

ROOT = HERE.parent
SAMPLE = ROOT / "sessions" / "one-handed-A4-vision.mcap"
TARGET_SEEK_MS, TARGET_SCRUB_MS, TARGET_LIST_MS = 100.0, 30.0, 500.0
LIST_COPIES = 200


class Page(Client):
    """The replay page as its websocket sees it: A's status, image and bend plot."""

    def __init__(self, url: str) -> None:
        super().__init__(0, url)
        self.uuids: dict[str, str] = {}
        self.shown: dict[str, float] = {}  # what arrived last: "image", "plot", "status" → wall time
        self.status_text = ""

    def _learn(self, m: dict, now: float) -> None:
        super()._learn(m, now)
        kind, props = m.get("type"), m.get("props") or {}
        if kind == "GuiSliderMessage" and props.get("label") == "Time (s)":
            self.uuids["timeline"] = m["uuid"]
        elif kind == "GuiImageMessage" and "a_image" not in self.uuids:
            self.uuids["a_image"] = m["uuid"]
        elif kind == "GuiUplotMessage" and "bend" not in self.uuids:
            self.uuids["bend"] = m["uuid"]
        elif kind == "GuiMarkdownMessage" and props.get("_markdown", "").startswith("**A**"):
            self.uuids["a_status"] = m["uuid"]
        elif kind == "GuiUpdateMessage":
            u, up = m["uuid"], m.get("updates") or {}
            if u == self.uuids.get("a_image") and "_data" in up:
                self.shown["image"] = now
            elif u == self.uuids.get("bend") and "data" in up:
                self.shown["plot"] = now
            elif u == self.uuids.get("a_status") and "_markdown" in up:
                self.status_text = up["_markdown"]
                self.shown["status"] = now

    @property
    def learned(self) -> bool:
        return all(k in self.uuids for k in ("timeline", "a_image", "bend", "a_status"))

    def _watched(self) -> tuple[bytes, ...]:
        return tuple(u.encode() for u in self.uuids.values())

    async def seek(self, t: float, timeout_s: float = 10.0) -> float:
        """Move the timeline to t; seconds until the frame and the plots of t arrived."""
        self.shown.clear()
        sent = time.monotonic()
        await self.ws.send(msgspec.msgpack.encode(
            vm.GuiUpdateMessage(self.uuids["timeline"], {"value": round(t, 3)}).as_serializable_dict()))
        want = f"t = {t:.3f} s"
        while time.monotonic() - sent < timeout_s:
            await self.listen(time.monotonic() + 0.05)
            if want in self.status_text and "image" in self.shown and "plot" in self.shown:
                return max(self.shown.values()) - sent
        raise TimeoutError(f"the page did not show {t:.3f} s within {timeout_s} s")


async def measure(url: str, start_s: float, end_s: float, seeks: int, scrubs: int) -> dict:
    page = Page(url)
    opened = time.monotonic()
    await page.connect()
    deadline = time.monotonic() + 600
    while not (page.learned and "t = " in page.status_text) and time.monotonic() < deadline:
        await page.listen(time.monotonic() + 0.5)  # the page builds, then opens the long recording
    if not page.learned:
        raise SystemExit("the replay page did not open the recording")
    open_s = time.monotonic() - opened
    rng = random.Random(0)
    seek = []
    for _ in range(seeks):
        seek.append(await page.seek(rng.uniform(start_s + 0.1, end_s - 0.1)))
    scrub = []
    t = start_s + (end_s - start_s) / 2
    for k in range(scrubs):
        scrub.append(await page.seek(t + 0.02 * k))
    await page.ws.close()
    return {"seek": seek, "scrub": scrub, "open_s": open_s}


def ms(x: float) -> float:
    return round(1000.0 * x, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--mb", type=float, default=100.0, help="size of the long recording (10^6 bytes)")
    parser.add_argument("--seeks", type=int, default=20)
    parser.add_argument("--scrubs", type=int, default=50)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        data.mkdir()
        big = data / "long-recording.mcap"
        print(f"building a {args.mb:.0f} MB recording …", file=sys.stderr)
        build_log(SAMPLE, big, Path(tmp) / "raw.mcap", args.mb)
        for i in range(LIST_COPIES):
            shutil.copy(SAMPLE, data / f"copy-{i:03d}.mcap")
        with served(data, 1) as base:
            lists = []
            for _ in range(3):
                t0 = time.perf_counter()
                with urllib.request.urlopen(base + "/api/sessions", timeout=120) as r:
                    listed = json.load(r)["sessions"]
                lists.append(time.perf_counter() - t0)
            summary = next(s for s in listed if s["id"] == "long-recording")
            print("opening the replay page on it …", file=sys.stderr)
            ws = base.replace("http://", "ws://") + "/replay/ws/" + open_view(base)
            got = asyncio.run(measure(ws, summary["start_s"], summary["end_s"], args.seeks, args.scrubs))
    out = {
        "recording_mb": round(summary["size_bytes"] / 1e6, 1),
        "recording_s": round(summary["duration_s"], 1),
        "open_s": round(got["open_s"], 2),
        "seek_ms_median": ms(statistics.median(got["seek"])),
        "seek_ms_max": ms(max(got["seek"])),
        "scrub_ms_median": ms(statistics.median(got["scrub"])),
        "scrub_ms_max": ms(max(got["scrub"])),
        "list_ms": ms(lists[0]),
        "list_ms_cached": ms(min(lists[1:])),
        "sessions_listed": len(listed),
        "targets": {"seek_ms": TARGET_SEEK_MS, "scrub_ms": TARGET_SCRUB_MS, "list_ms": TARGET_LIST_MS},
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"  recording: {out['recording_mb']} MB, {out['recording_s']} s; the page opened it in {out['open_s']} s")
    print(f"  seek to the frame and plots on the page: {out['seek_ms_median']} ms median, {out['seek_ms_max']} max "
          f"(target ≤ {TARGET_SEEK_MS:.0f})")
    print(f"  scrub (seeks 20 ms apart): {out['scrub_ms_median']} ms median, {out['scrub_ms_max']} max "
          f"(target ≤ {TARGET_SCRUB_MS:.0f})")
    print(f"  list {out['sessions_listed']} sessions: {out['list_ms']} ms the first time, {out['list_ms_cached']} ms "
          f"after (target ≤ {TARGET_LIST_MS:.0f})")


def open_view(base: str) -> str:
    """GET /replay?a=long-recording as a browser does; the token its page would connect with."""
    with urllib.request.urlopen(base + "/replay?a=long-recording", timeout=600) as r:
        html = r.read().decode()
    start = html.index('"/replay/ws/" + "') + len('"/replay/ws/" + "')
    return html[start:html.index('"', start)]


if __name__ == "__main__":
    main()
