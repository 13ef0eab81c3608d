"""The replay page draws a B that arrives from another thread (a fit's simulation) even when
it comes while a redraw of the old state is under way and the player is paused: B's status
line shows its time, never stays at "B —". The change is made at that exact point."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from tests.waiting import wait_until
from tests.webapp.live_tabs import viser_client
from webapp.config import Settings
from webapp.main import create_app

SAMPLES = Path(__file__).resolve().parents[2] / "sessions"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    data = tmp_path_factory.mktemp("redraw")
    for name in ("one-handed-A4-vision.mcap", "one-handed-A5-vision.mcap"):
        shutil.copy(SAMPLES / name, data / name)
    with TestClient(create_app(Settings(data_dir=data, max_simulations=1))) as c:
        yield c


def test_a_b_set_while_a_paused_page_is_redrawing_is_drawn(client):
    views = client.app.state.replay
    r = client.get("/replay", params={"a": "one-handed-A4-vision", "t": 1.0})
    token = next(t for t, v in views._views.items() if v.state.get("a") == "one-handed-A4-vision"
                 and t in r.text)
    ws, stop = viser_client(views.port(token))
    try:
        view = views._views[token]
        page = wait_until(lambda: next(iter(view.pages.values()), None), timeout_s=30)
        wait_until(lambda: "t = 1.000 s" in page.a_status.content, timeout_s=30)
        assert page.b is None and not page.player.playing
        b = page.store.get("one-handed-A5-vision")
        draw_side = page._draw_side
        set_during = []

        def draw_then_set_b(key, *args):
            draw_side(key, *args)
            if key == "a" and not set_during:  # B arrives mid-redraw, as a fit's thread may set it
                set_during.append(True)
                page.set_b(page._side(b))

        page._draw_side = draw_then_set_b
        page.player.seek(1.2)  # a redraw (the old state: no B yet), and then no other change
        wait_until(lambda: set_during, timeout_s=10)
        text = wait_until(lambda: "t = " in page.b_status.content and page.b_status.content, timeout_s=10)
        assert text.startswith("**B**") and "A5" in text
    finally:
        stop.set()
        ws.close()
