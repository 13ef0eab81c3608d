"""GET /replay parks its link's state under a token of its own; its websocket claims it and is
carried to that page's own scene server only."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from webapp.config import Settings
from webapp.main import create_app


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


def test_the_number_of_open_pages_is_capped_per_address_and_in_all_and_a_refusal_says_why(client):
    views = client.app.state.replay
    before = set(views._views)
    for _ in range(views.per_address + 1):
        r = client.get("/replay")
        if r.status_code != 200:
            break
    assert r.status_code == 429 and "from your address" in r.text and r.headers["retry-after"]
    for t in set(views._views) - before:
        views.close_view(t)
    others = [views.open({}, f"10.1.{k // 250}.{k % 250}") for k in range(views.cap - views.open_count)]
    assert len(others) > 0
    r = client.get("/replay")
    assert r.status_code == 503 and f"the server has {views.cap} replay pages open" in r.text
    for t in set(views._views) - before:
        views.close_view(t)
