"""GET /replay opens a view of its own; its websocket is carried to that view only."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from webapp.config import Settings
from webapp.main import create_app
from webapp.replay.views import TooManyViews


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("d"), max_simulations=1))) as c:
        yield c


def token_of(html: str) -> str:
    return re.search(r'"/replay/ws/" \+ "([^"]+)"', html).group(1)


def test_each_page_gets_its_own_view_and_the_link_state(client):
    r = client.get("/replay", params={"a": "one-handed-A4-vision", "t": 1.39, "align": "trigger"})
    assert r.status_code == 200 and "<title>paperviz · replay</title>" in r.text
    first = token_of(r.text)
    second = token_of(client.get("/replay").text)
    views = client.app.state.replay
    assert first != second and views.port(first) and views.port(second) != views.port(first)
    assert views._views[first].state == {"a": "one-handed-A4-vision", "t": 1.39, "align": "trigger"}


def test_bad_link_values_are_refused_and_a_made_up_token_gets_no_scene(client):
    assert client.get("/replay", params={"t": "soon"}).status_code == 422
    assert client.get("/replay", params={"offset": 99}).status_code == 422
    with pytest.raises(WebSocketDisconnect) as closed:
        with client.websocket_connect("/replay/ws/not-a-token", subprotocols=["viser-v1.1.1"]) as ws:
            ws.receive_bytes()
    assert closed.value.code == 1008


def test_the_number_of_open_pages_is_capped(client):
    views = client.app.state.replay
    made = []
    try:
        while True:
            made.append(views.open({}))
    except TooManyViews:
        pass
    assert views.open_count == views.cap
    assert client.get("/replay").status_code == 503
    for t in made:
        views._close(t)
