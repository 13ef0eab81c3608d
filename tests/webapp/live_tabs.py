"""Pages for tests without a browser: a websocket client on a viser server, as a browser's
viser client is, and (for the live demo) the LiveSession the server made for it."""

from __future__ import annotations

import threading

import websockets.sync.client

from tests.waiting import wait_until


def camera_hello() -> bytes:
    """The first message a browser's viser client sends: its camera."""
    import msgspec.msgpack
    from viser._messages import ViewerCameraMessage

    m = ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.4, 0.2), fov=1.0, near=0.01, far=100.0,
                            image_height=800, image_width=1200, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(m.as_serializable_dict())


def viser_client(port: int):
    """A websocket client on the viser server at port, as a browser's page is, reading
    everything it is sent: (the socket, an Event that stops the reading)."""
    ws = websockets.sync.client.connect(f"ws://127.0.0.1:{port}/",
                                        subprotocols=["viser-v" + __import__("viser").__version__],
                                        max_size=None, compression=None)
    stop = threading.Event()

    def read() -> None:
        while not stop.is_set():
            try:
                ws.recv(timeout=1)
            except TimeoutError:
                continue
            except Exception:
                return

    threading.Thread(target=read, daemon=True).start()
    ws.send(camera_hello())  # viser counts a client as connected once it has said where its camera is
    return ws, stop


def viser_tab(app):
    """A live tab: a viser client on the scene server, and the LiveSession made for it."""
    before = set(app.state.hub.sessions)
    ws, stop = viser_client(app.state.viser.get_port())
    new = wait_until(lambda: set(app.state.hub.sessions) - before)
    return ws, stop, app.state.hub.sessions[new.pop()]
