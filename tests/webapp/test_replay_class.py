"""A class on the replay page, through a real `paperviz serve` and its one port: 30 pages
opened at once each show their own link (A, B, the time), GETs that never connect keep nobody
out, and an address over its cap is told why."""

from __future__ import annotations

import asyncio
import re
import shutil
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import msgspec
import pytest
import viser
import websockets
import zstandard

from tests.net import Server, get_json
from tests.webapp.live_tabs import camera_hello
from webapp.replay.views import MAX_PAGES_PER_ADDRESS, PENDING_S

SAMPLES = Path(__file__).resolve().parents[2] / "sessions"
NAMES = ("one-handed-A4-vision", "one-handed-A5-vision", "one-handed-A4-open-loop")
OPEN_S = 240.0  # a page may take this long to show on a loaded machine: 30 are built at once on 2 cores


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    data = tmp_path_factory.mktemp("class")
    for name in NAMES:
        shutil.copy(SAMPLES / f"{name}.mcap", data / f"{name}.mcap")
    with Server(data, max_simulations=1) as s:
        s.labels = {x["id"]: x["label"] for x in get_json(s.url + "/api/sessions")["sessions"]}
        yield s


def get(url: str) -> tuple[int, str, dict]:
    try:
        with urllib.request.urlopen(url, timeout=60) as r:
            return r.status, r.read().decode(), {k.lower(): v for k, v in r.headers.items()}
    except urllib.error.HTTPError as err:
        return err.code, err.read().decode(), {k.lower(): v for k, v in err.headers.items()}


def token_of(html: str) -> str:
    return re.search(r'"/replay/ws/" \+ "([^"]+)"', html).group(1)


async def connect(url: str):
    return await websockets.connect(url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                                    compression=None)


class ReplayTab:
    """A replay page as its websocket sees it (a browser's viser client): A's and B's status lines."""

    def __init__(self) -> None:
        self.uuids: dict[str, str] = {}
        self.text = {"A": "", "B": ""}
        self.ws = None

    async def open(self, base: str, link: dict) -> None:
        status, html, _ = await asyncio.to_thread(get, base + "/replay?" + urllib.parse.urlencode(link))
        assert status == 200, html
        self.url = base.replace("http", "ws") + "/replay/ws/" + token_of(html)
        self.ws = await connect(self.url)
        await self.ws.send(camera_hello())

    async def read_until(self, shown, timeout_s: float = OPEN_S) -> bool:
        end = time.monotonic() + timeout_s
        while not shown(self.text) and time.monotonic() < end:
            try:
                frame = await asyncio.wait_for(self.ws.recv(), timeout=max(0.01, end - time.monotonic()))
            except asyncio.TimeoutError:
                break
            size = int.from_bytes(frame[8:16], "little")
            for m in msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(frame[16:16 + size]))["messages"]:
                self._learn(m)
        return shown(self.text)

    def _learn(self, m: dict) -> None:
        """A status line is told by its text ("**A** …"), which viser may send with the markdown
        made or in an update right after it."""
        if m.get("type") not in ("GuiMarkdownMessage", "GuiUpdateMessage"):
            return
        text = (m.get("props") or m.get("updates") or {}).get("_markdown")
        if text is None:
            return
        if text[:6] in ("**A** ", "**B** "):
            self.uuids.setdefault(m["uuid"], text[2])
        if m["uuid"] in self.uuids:
            self.text[self.uuids[m["uuid"]]] = text


def link(i: int) -> dict:
    """Page i's own link: its A, B, time and alignment."""
    return {"a": NAMES[i % 3], "b": NAMES[(i + 1) % 3], "t": round(0.1 + 0.05 * i, 3),
            "align": ("start", "trigger")[i % 2]}


def its_own(server, i: int):
    want = link(i)

    def shown(text: dict) -> bool:
        return (server.labels[want["a"]] in text["A"] and f"t = {want['t']:.3f} s" in text["A"]
                and server.labels[want["b"]] in text["B"] and "t = " in text["B"])
    return shown


def test_30_pages_opened_at_once_each_show_their_own_link(server):
    async def class_of_30() -> list[bool]:
        tabs = [ReplayTab() for _ in range(30)]
        await asyncio.gather(*(t.open(server.url, link(i)) for i, t in enumerate(tabs)))
        try:
            return list(await asyncio.gather(*(t.read_until(its_own(server, i)) for i, t in enumerate(tabs))))
        finally:
            for t in tabs:
                await t.ws.close()

    shown = asyncio.run(class_of_30())
    assert shown == [True] * 30, [i for i, ok in enumerate(shown) if not ok]


def test_a_page_opened_after_8_gets_that_never_connect_opens(server):
    for i in range(8):
        assert get(server.url + "/replay?" + urllib.parse.urlencode(link(i)))[0] == 200

    async def one() -> bool:
        tab = ReplayTab()
        await tab.open(server.url, link(9))
        try:
            return await tab.read_until(its_own(server, 9))
        finally:
            await tab.ws.close()

    assert asyncio.run(one())


def test_an_address_over_its_cap_is_told_why_and_let_in_once_its_unconnected_pages_expire(server):
    for _ in range(MAX_PAGES_PER_ADDRESS + 1):
        status, html, headers = get(server.url + "/replay")
        if status != 200:
            break
    assert status == 429, status
    assert "replay pages are open or opening from your address" in html and "reload" in html
    assert headers.get("retry-after")
    time.sleep(PENDING_S + 0.5)

    async def one() -> bool:
        tab = ReplayTab()
        await tab.open(server.url, link(4))
        try:
            return await tab.read_until(its_own(server, 4))
        finally:
            await tab.ws.close()

    assert asyncio.run(one())


def test_a_second_socket_on_a_page_s_token_gets_no_scene_and_leaves_the_page_open(server):
    async def twice() -> None:
        tab = ReplayTab()
        await tab.open(server.url, link(2))
        try:
            assert await tab.read_until(its_own(server, 2))
            with pytest.raises((websockets.InvalidStatus, websockets.ConnectionClosed)):
                again = await connect(tab.url)  # refused at the handshake, or closed at once
                await asyncio.wait_for(again.recv(), timeout=10)
            end = time.monotonic() + 3.0  # the first page's socket stays open: reading it raises nothing
            while time.monotonic() < end:
                try:
                    await asyncio.wait_for(tab.ws.recv(), timeout=max(0.01, end - time.monotonic()))
                except asyncio.TimeoutError:
                    break
            await tab.ws.ping()
        finally:
            await tab.ws.close()

    asyncio.run(twice())
