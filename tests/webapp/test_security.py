"""Who may connect (issue 13, part 5): a foreign Origin is refused on the API and on the scene's
websockets, the server's own and configured origins pass, requests without an Origin pass;
the relay's message size limit; viser's own socket on loopback only; uploads and deletes
turned off by settings, by environment and by `paperviz serve` flags."""

from __future__ import annotations

import contextlib
import shutil
import socket
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
import viser
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse

from tests.net import Server
from tests.waiting import wait_until
from webapp.config import Settings
from webapp.main import create_app
from webapp.relay import MAX_MESSAGE_BYTES

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sessions"
OWN = "http://127.0.0.1:8000"
FOREIGN = "https://evil.example"
PROTOCOL = [f"viser-v{viser.__version__}"]


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("data")
    shutil.copy(SAMPLES / "one-handed-A4-vision.mcap", folder)
    return folder


def make_client(data_dir, base_url: str = OWN, **settings) -> TestClient:
    return TestClient(create_app(Settings(data_dir=data_dir, max_simulations=1, **settings)), base_url=base_url)


@pytest.fixture(scope="module")
def client(data_dir):
    with make_client(data_dir) as c:
        wait_until(lambda: c.get("/api/health").json()["status"] == "ok")
        yield c


def upload(client, origin: str | None = None, name: str = "one-handed-A4-open-loop.mcap"):
    headers = {"origin": origin} if origin else {}
    return client.post("/api/sessions", headers=headers,
                       files={"file": (name, (SAMPLES / name).read_bytes(), "application/octet-stream")})


def listed(client) -> set[str]:
    return {s["id"] for s in client.get("/api/sessions").json()["sessions"]}


# -- the API


def test_a_foreign_origin_is_refused_on_the_api_and_changes_nothing(client):
    before = listed(client)
    r = upload(client, FOREIGN)
    assert r.status_code == 403 and "'https://evil.example' are not allowed" in r.json()["detail"]
    assert "PAPERVIZ_ALLOWED_ORIGINS" in r.json()["detail"]
    run = client.post("/api/runs", json={"scenario": "one-handed"}, headers={"origin": FOREIGN})
    assert run.status_code == 403
    sid = upload(client).json()["id"]
    gone = client.delete(f"/api/sessions/{sid}", headers={"origin": "null"})  # a sandboxed frame, a file: page
    assert gone.status_code == 403 and sid in listed(client)
    assert listed(client) == before | {sid}
    assert client.get("/api/health").status_code == 200  # and the server answers as before


def test_the_servers_own_origin_and_no_origin_are_allowed(client):
    own = upload(client, OWN)
    assert own.status_code == 201, own.text
    bare = upload(client)  # curl, CI, schemathesis: no browser page behind it
    assert bare.status_code == 201 and {own.json()["id"], bare.json()["id"]} <= listed(client)
    assert client.delete(f"/api/sessions/{own.json()['id']}", headers={"origin": OWN}).status_code == 204


def test_another_port_or_scheme_of_the_same_host_is_foreign(client):
    assert upload(client, "http://127.0.0.1:9999").status_code == 403
    assert upload(client, "https://127.0.0.1:8000").status_code == 403


def test_a_dns_name_pointed_at_a_loopback_server_is_foreign(data_dir):
    # DNS rebinding: a page on rebind.example, its name now resolving to 127.0.0.1, sends its
    # own Host and Origin; a loopback server's own origin is a loopback name only.
    with make_client(data_dir, base_url="http://rebind.example:8000") as c:
        r = upload(c, "http://rebind.example:8000")
        assert r.status_code == 403 and "not allowed" in r.json()["detail"]


def test_on_every_interface_the_host_the_browser_used_is_the_servers_own(data_dir):
    with make_client(data_dir, base_url="http://lab-pc.local:8000", host="0.0.0.0") as c:
        assert upload(c, "http://lab-pc.local:8000").status_code == 201
        assert upload(c, FOREIGN).status_code == 403


def test_configured_origins_are_allowed_and_replace_the_default(data_dir, monkeypatch):
    monkeypatch.setenv("PAPERVIZ_ALLOWED_ORIGINS", "https://paper.example.org/, http://localhost:5173")
    settings = Settings(data_dir=data_dir, max_simulations=1)
    with TestClient(create_app(settings), base_url=OWN) as c:
        assert upload(c, "https://paper.example.org").status_code == 201  # behind a TLS proxy
        assert upload(c, "https://PAPER.example.org:443").status_code == 201  # the same origin, spelled otherwise
        assert upload(c, "http://localhost:5173").status_code == 201
        r = upload(c, OWN)
        assert r.status_code == 403 and "https://paper.example.org" in r.json()["detail"]


# -- the websockets


def test_a_foreign_origin_is_refused_at_the_scene_websockets_handshake(client):
    for path in ("/live", "/replay/ws/any-token"):
        with pytest.raises(WebSocketDenialResponse) as refused:
            with client.websocket_connect(path, subprotocols=PROTOCOL, headers={"origin": FOREIGN}):
                pass
        assert refused.value.status_code == 403 and "not allowed" in refused.value.json()["detail"]
    assert client.get("/api/live").json()["clients"] == 0  # no tab was made for it


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A real `paperviz serve` (uvicorn, its websocket limits and all) on a loopback port."""
    folder = tmp_path_factory.mktemp("served")
    with _serve(folder) as url:
        yield url


@pytest.mark.parametrize("own", [True, False], ids=["own-origin", "no-origin"])
def test_the_live_scene_opens_from_its_own_origin_or_without_one(served, own):
    from websockets.sync.client import connect

    origin = served if own else None
    with connect(served.replace("http", "ws") + "/live", subprotocols=PROTOCOL, origin=origin,
                 open_timeout=30, max_size=None) as ws:
        assert ws.subprotocol == PROTOCOL[0]
        assert len(ws.recv(timeout=30)) > 0  # the scene's first messages come through the relay


def test_a_foreign_origin_is_refused_at_a_real_servers_handshake(served):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    with pytest.raises(InvalidStatus) as refused:
        connect(served.replace("http", "ws") + "/live", subprotocols=PROTOCOL, origin=FOREIGN, open_timeout=10)
    assert refused.value.response.status_code == 403


def test_a_scene_message_over_the_limit_is_closed_with_1009_and_the_server_goes_on(served):
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    url = served.replace("http", "ws") + "/live"
    with connect(url, subprotocols=PROTOCOL, origin=served, open_timeout=30, max_size=None) as ws:
        ws.recv(timeout=30)
        ws.send(bytes(MAX_MESSAGE_BYTES + 1))
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                ws.recv(timeout=30)
    assert closed.value.rcvd.code == 1009 and "too big" in closed.value.rcvd.reason
    assert _http(served + "/api/health") == 200
    with connect(url, subprotocols=PROTOCOL, open_timeout=30, max_size=None) as ws:  # the next tab is served
        assert len(ws.recv(timeout=30)) > 0


def _listening_addresses(port: int) -> set[str]:
    """The local addresses a TCP port listens on, from /proc/net/tcp{,6} (hex, as the kernel writes them)."""
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                out.add(address)
    return out


def test_the_scene_servers_own_sockets_listen_on_loopback_only(client):
    if not Path("/proc/net/tcp").exists():
        pytest.skip("needs Linux's /proc/net/tcp")
    assert client.get("/replay").status_code == 200  # parks a page; port() below starts its scene server
    views = client.app.state.replay
    ports = [client.app.state.viser.get_port()] + [views.port(token) for token in list(views._views)]
    outside = _outside_address()
    assert len(ports) >= 2
    for port in ports:
        assert _listening_addresses(port) == {"0100007F"}  # 127.0.0.1, nothing else (no 0.0.0.0, no ::)
        if outside is not None:
            with pytest.raises(OSError):
                socket.create_connection((outside, port), timeout=2).close()


def _outside_address() -> str | None:
    """This machine's address on its default route (no packet is sent), if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


# -- uploads and deletes turned off


def test_uploads_off_refuse_before_reading_and_deletes_off_keep_the_session(data_dir):
    with make_client(data_dir) as open_server:
        sid = upload(open_server).json()["id"]
    with make_client(data_dir, allow_uploads=False, allow_delete=False, max_upload_mb=1) as c:
        # Over the size limit too: the answer is the real reason, before a byte of it is read.
        r = c.post("/api/sessions", content=b"x", headers={"content-length": "5000000000",
                                                          "content-type": "multipart/form-data; boundary=b"})
        assert r.status_code == 403 and r.json()["detail"] == "uploads are turned off on this server"
        assert upload(c).status_code == 403
        d = c.delete(f"/api/sessions/{sid}")
        assert d.status_code == 403 and d.json()["detail"] == "deleting sessions is turned off on this server"
        assert sid in listed(c)


def test_the_environment_turns_uploads_and_deletes_off(data_dir, monkeypatch):
    with make_client(data_dir) as open_server:
        sid = upload(open_server).json()["id"]
    monkeypatch.setenv("PAPERVIZ_ALLOW_UPLOADS", "false")
    monkeypatch.setenv("PAPERVIZ_ALLOW_DELETE", "0")
    with TestClient(create_app(Settings(data_dir=data_dir, max_simulations=1))) as c:
        assert upload(c).status_code == 403
        assert c.delete(f"/api/sessions/{sid}").status_code == 403 and sid in listed(c)


def _http(url: str, method: str = "GET", headers: dict | None = None, body: bytes | None = None) -> int:
    request = urllib.request.Request(url, data=body, method=method, headers=headers or {})
    try:
        with urllib.request.urlopen(request, timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as err:
        return err.code


def test_paperviz_serve_flags_reach_a_real_server(tmp_path):
    """`paperviz serve --allowed-origins … --no-uploads --no-delete` under uvicorn: a foreign
    origin gets 403 at the websocket handshake, the configured one gets the scene."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    kept = "0123456789abcdef0123456789abcdef"
    (tmp_path / "uploads").mkdir()
    shutil.copy(SAMPLES / "one-handed-A4-open-loop.mcap", tmp_path / "uploads" / f"{kept}.mcap")
    flags = ("--allowed-origins", "https://paper.example.org", "--no-uploads", "--no-delete")
    with _serve(tmp_path, flags) as url:
        assert _http(url + "/api/sessions", "POST", {"content-type": "multipart/form-data; boundary=b"}, b"--b--") == 403
        assert _http(url + f"/api/sessions/{kept}", "DELETE", {"origin": "https://paper.example.org"}) == 403
        assert _http(url + f"/api/sessions/{kept}") == 200
        assert _http(url + "/api/runs", "POST", {"origin": url, "content-type": "application/json"}, b"{}") == 403
        with pytest.raises(InvalidStatus) as refused:
            connect(url.replace("http", "ws") + "/live", subprotocols=PROTOCOL, origin=FOREIGN, open_timeout=10)
        assert refused.value.response.status_code == 403
        ws = connect(url.replace("http", "ws") + "/live", subprotocols=PROTOCOL, origin="https://paper.example.org",
                     open_timeout=30, max_size=None)
        try:
            assert len(ws.recv(timeout=30)) > 0
        finally:
            ws.close()


@contextlib.contextmanager
def _serve(data_dir: Path, flags: tuple[str, ...] = ()) -> Iterator[str]:
    """`paperviz serve` in a process of its own (tests/net.py), one simulation slot; its URL once ready."""
    with Server(data_dir, max_simulations=None, extra=flags, env={"PAPERVIZ_MAX_SIMULATIONS": "1"}) as server:
        yield server.url
