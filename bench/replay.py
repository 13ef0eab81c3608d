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
- a class: --pages replay pages (30) opened at once on a server of their own (the shipped
  samples), each its own link (A, B, time, alignment): `pages_open` (pages that showed their
  own state: A at its link's time, B beside it), `p95_ms_open` (from the GET to that page's
  first full GUI: the websocket, the page built, A and B drawn) and `rss_mb_per_page` (the
  server's process tree, workers included, with them open against before, per page open).
Targets: seek ≤ 100 ms, scrub ≤ 30 ms, list ≤ 500 ms; 30 pages open, ≤ 30 MB each.

    .venv/bin/python bench/replay.py --mb 0 --json   # only the class of 30
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import json
import random
import shutil
import statistics
import sys
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import msgspec
from viser import _messages as vm

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from log import build_log  # noqa: E402  (bench/log.py: the long recording)
from serve import Client, served  # noqa: E402  (bench/serve.py: a websocket client)
from soak import rss_mb, tree  # noqa: E402  (bench/soak.py: a process tree's RSS)
from tests.net import Server  # noqa: E402  (the one way a real server is started)

ROOT = HERE.parent
SAMPLE = ROOT / "sessions" / "one-handed-A4-vision.mcap"
TARGET_SEEK_MS, TARGET_SCRUB_MS, TARGET_LIST_MS = 100.0, 30.0, 500.0
TARGET_PAGES, TARGET_MB_PER_PAGE = 30, 30.0
CLASS_SAMPLES = ("one-handed-A4-vision", "one-handed-A5-vision", "one-handed-A4-open-loop")
OPEN_TIMEOUT_S = 180.0
LIST_COPIES = 200


class Page(Client):
    """The replay page as its websocket sees it: A's status, image and bend plot."""

    def __init__(self, url: str) -> None:
        super().__init__(0, url)
        self.uuids: dict[str, str] = {}
        self.shown: dict[str, float] = {}  # what arrived last: "image", "plot", "status" → wall time
        self.status_text = ""
        self.b_status_text = ""

    def _learn(self, m: dict, now: float) -> None:
        super()._learn(m, now)
        kind, props = m.get("type"), m.get("props") or {}
        if kind == "GuiSliderMessage" and props.get("label") == "Time (s)":
            self.uuids["timeline"] = m["uuid"]
        elif kind == "GuiImageMessage" and "a_image" not in self.uuids:
            self.uuids["a_image"] = m["uuid"]
        elif kind == "GuiUplotMessage" and "bend" not in self.uuids:
            self.uuids["bend"] = m["uuid"]
        elif kind == "GuiMarkdownMessage":
            self._status_line(m["uuid"], props.get("_markdown", ""))
        elif kind == "GuiUpdateMessage":
            u, up = m["uuid"], m.get("updates") or {}
            self._status_line(u, up.get("_markdown", ""))
            if u == self.uuids.get("a_image") and "_data" in up:
                self.shown["image"] = now
            elif u == self.uuids.get("bend") and "data" in up:
                self.shown["plot"] = now
            elif u == self.uuids.get("a_status") and "_markdown" in up:
                self.status_text = up["_markdown"]
                self.shown["status"] = now
            elif u == self.uuids.get("b_status") and "_markdown" in up:
                self.b_status_text = up["_markdown"]

    def _status_line(self, uuid: str, text: str) -> None:
        """A's and B's status lines are told by their text ("**A** …"), which viser may send
        with the markdown made or in an update right after it."""
        for side in ("a", "b"):
            if text.startswith(f"**{side.upper()}** "):
                self.uuids.setdefault(f"{side}_status", uuid)

    @property
    def learned(self) -> bool:
        return all(k in self.uuids for k in ("timeline", "a_image", "bend", "a_status", "b_status"))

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


def class_link(i: int) -> dict:
    """Page i's link: its own A, B, time and alignment."""
    n = len(CLASS_SAMPLES)
    return {"a": CLASS_SAMPLES[i % n], "b": CLASS_SAMPLES[(i + 1) % n], "t": round(0.1 + 0.05 * i, 3),
            "align": ("start", "trigger")[i % 2]}


def get_token(base: str, query: dict) -> tuple[str | None, str]:
    """GET /replay?query as a browser does: (the token its page connects with, or None; why not)."""
    try:
        html = urllib.request.urlopen(base + "/replay?" + urllib.parse.urlencode(query), timeout=60).read().decode()
    except urllib.error.HTTPError as err:
        return None, f"GET {err.code}"
    except OSError as err:
        return None, f"GET failed: {err}"
    start = html.index('"/replay/ws/" + "') + len('"/replay/ws/" + "')
    return html[start:html.index('"', start)], ""


async def open_page(base: str, link: dict, labels: dict[str, str], pool) -> tuple[Page | None, float | None, str]:
    """Open one page of the class: (its client, seconds from the GET until it showed its own
    state, or None with why not)."""
    start = time.monotonic()
    token, why = await asyncio.get_running_loop().run_in_executor(pool, get_token, base, link)
    if token is None:
        return None, None, why
    page = Page(base.replace("http://", "ws://") + "/replay/ws/" + token)
    try:
        await page.connect()
    except Exception as err:  # noqa: BLE001 - a refused socket is a page that did not open: counted
        return None, None, f"websocket: {type(err).__name__}"
    want_a = (labels[link["a"]], f"t = {link['t']:.3f} s")
    deadline = start + OPEN_TIMEOUT_S

    def shown() -> bool:
        return (page.learned and all(w in page.status_text for w in want_a)
                and labels[link["b"]] in page.b_status_text and "t = " in page.b_status_text)

    try:
        while not shown() and time.monotonic() < deadline:
            await page.listen(min(deadline, time.monotonic() + 0.2))
    except Exception as err:  # noqa: BLE001 - the server closed the socket
        return page, None, f"closed: {type(err).__name__}"
    if not shown():
        return page, None, "did not show its state"
    return page, time.monotonic() - start, ""


async def open_class(base: str, n: int, labels: dict[str, str], pid: int) -> dict:
    """n replay pages opened at once, each its own link; held open while the server's RSS is read."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=n) as pool:
        first, _, why = await open_page(base, class_link(0), labels, pool)  # one-time costs (imports, caches) first
        if first is None or why:
            raise SystemExit(f"the first replay page did not open: {why}")
        await first.ws.close()
        await asyncio.sleep(3.0)
        before = rss_mb(tree(pid))
        got = await asyncio.gather(*(open_page(base, class_link(i), labels, pool) for i in range(n)))
    after = rss_mb(tree(pid))
    for page, _, _ in got:
        if page is not None and page.ws is not None:
            await page.ws.close()
    opened = sorted(s for _, s, _ in got if s is not None)
    failed: dict[str, int] = {}
    for _, s, why in got:
        if s is None:
            failed[why] = failed.get(why, 0) + 1
    return {
        "pages": n,
        "pages_open": len(opened),
        "pages_failed": failed,
        "p95_ms_open": ms(opened[min(len(opened) - 1, int(0.95 * len(opened)))]) if opened else None,
        "median_ms_open": ms(statistics.median(opened)) if opened else None,
        "rss_mb_before": round(before, 1),
        "rss_mb_open": round(after, 1),
        "rss_mb_per_page": round((after - before) / len(opened), 1) if opened else None,
    }


def measure_class(n: int) -> dict:
    """The class on a server of its own over the shipped samples A and B come from."""
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        data.mkdir()
        for name in CLASS_SAMPLES:
            shutil.copy(ROOT / "sessions" / f"{name}.mcap", data / f"{name}.mcap")
        with Server(data, max_simulations=1) as server:
            labels = {s["id"]: s["label"] for s in json.load(urllib.request.urlopen(server.url + "/api/sessions",
                                                                                  timeout=60))["sessions"]}
            print(f"opening {n} replay pages at once …", file=sys.stderr)
            return asyncio.run(open_class(server.url, n, labels, server.proc.pid))


def ms(x: float) -> float:
    return round(1000.0 * x, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--mb", type=float, default=100.0, help="size of the long recording (10^6 bytes)")
    parser.add_argument("--seeks", type=int, default=20)
    parser.add_argument("--scrubs", type=int, default=50)
    parser.add_argument("--pages", type=int, default=TARGET_PAGES, help="replay pages opened at once (0: none)")
    args = parser.parse_args()
    out = {}
    if args.pages:
        out.update(measure_class(args.pages))
        out["targets_class"] = {"pages_open": TARGET_PAGES, "rss_mb_per_page": TARGET_MB_PER_PAGE}
    if args.mb:
        out.update(measure_long(args))
    if args.json:
        print(json.dumps(out))
        return
    if args.pages:
        print(f"  {out['pages_open']} of {out['pages']} replay pages opened at once showed their own state "
              f"(failed: {out['pages_failed'] or 'none'}); open p95 {out['p95_ms_open']} ms, median "
              f"{out['median_ms_open']} ms; server RSS {out['rss_mb_before']} → {out['rss_mb_open']} MB, "
              f"{out['rss_mb_per_page']} MB a page (target {TARGET_PAGES} pages, ≤ {TARGET_MB_PER_PAGE:.0f} MB each)")
    if args.mb:
        print_long(out)


def measure_long(args) -> dict:
    """The long recording: its listing among copies, its opening, seeks and scrubs."""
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
            token, why = get_token(base, {"a": "long-recording"})
            if token is None:
                raise SystemExit(f"the replay page did not open: {why}")
            ws = base.replace("http://", "ws://") + "/replay/ws/" + token
            got = asyncio.run(measure(ws, summary["start_s"], summary["end_s"], args.seeks, args.scrubs))
    return {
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


def print_long(out: dict) -> None:
    print(f"  recording: {out['recording_mb']} MB, {out['recording_s']} s; the page opened it in {out['open_s']} s")
    print(f"  seek to the frame and plots on the page: {out['seek_ms_median']} ms median, {out['seek_ms_max']} max "
          f"(target ≤ {TARGET_SEEK_MS:.0f})")
    print(f"  scrub (seeks 20 ms apart): {out['scrub_ms_median']} ms median, {out['scrub_ms_max']} max "
          f"(target ≤ {TARGET_SCRUB_MS:.0f})")
    print(f"  list {out['sessions_listed']} sessions: {out['list_ms']} ms the first time, {out['list_ms_cached']} ms "
          f"after (target ≤ {TARGET_LIST_MS:.0f})")


if __name__ == "__main__":
    main()
