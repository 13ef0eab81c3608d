"""A viser server of its own for every open replay page.

A replay page's link names what it shows (`/replay?a=ID&b=ID&t=1.39&align=trigger`), and
viser's websocket tells the server nothing of the page's URL. So every GET of /replay opens
a view: a viser server on loopback with the link's state, under a random token; the page
is told to open its websocket at /replay/ws/<token>, which the relay carries to that view's
server, whose client then gets a page built from the state. A view nobody connected to
within EXPIRE_S, or whose page closed, is shut down; at most `cap` are open at once.
"""

from __future__ import annotations

import contextlib
import io
import logging
import secrets
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import viser

log = logging.getLogger("paperviz.replay")

EXPIRE_S = 60.0


class TooManyViews(Exception):
    def __init__(self, cap: int) -> None:
        self.cap = cap
        super().__init__(f"{cap} replay pages are open already")


@dataclass
class View:
    token: str
    state: dict
    server: viser.ViserServer
    opened_s: float
    pages: dict[int, Any] = field(default_factory=dict)
    ever_connected: bool = False


class ReplayViews:
    """make_page(client, state, view) builds the page for a client of a view's server."""

    def __init__(self, make_page: Callable[[viser.ClientHandle, dict, View], Any], cap: int = 8) -> None:
        self.make_page = make_page
        self.cap = cap
        self._views: dict[str, View] = {}
        self._lock = threading.Lock()

    def open(self, state: dict) -> str:
        self.sweep()
        with self._lock:
            if len(self._views) >= self.cap:
                raise TooManyViews(self.cap)
        with contextlib.redirect_stdout(io.StringIO()):  # its banner names a port users must not use
            server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        token = secrets.token_urlsafe(16)
        view = View(token, dict(state), server, time.monotonic())
        server.on_client_connect(lambda client: self._connect(view, client))
        server.on_client_disconnect(lambda client: self._disconnect(view, client))
        with self._lock:
            self._views[token] = view
        return token

    def port(self, token: str) -> int | None:
        with self._lock:
            view = self._views.get(token)
        return view.server.get_port() if view is not None else None

    def _connect(self, view: View, client: viser.ClientHandle) -> None:
        view.ever_connected = True
        try:
            view.pages[client.client_id] = self.make_page(client, view.state, view)
        except Exception:
            log.exception("replay: could not build the page")

    def _disconnect(self, view: View, client: viser.ClientHandle) -> None:
        page = view.pages.pop(client.client_id, None)
        if page is not None:
            page.close()
        if not view.pages:
            threading.Thread(target=self._close, args=(view.token,), daemon=True).start()

    def _close(self, token: str) -> None:
        with self._lock:
            view = self._views.pop(token, None)
        if view is not None:
            for page in list(view.pages.values()):
                page.close()
            view.server.stop()

    def sweep(self) -> None:
        """Close views nobody connected to in time."""
        now = time.monotonic()
        with self._lock:
            stale = [t for t, v in self._views.items() if not v.ever_connected and now - v.opened_s > EXPIRE_S]
        for t in stale:
            self._close(t)

    def close(self) -> None:
        with self._lock:
            tokens = list(self._views)
        for t in tokens:
            self._close(t)

    @property
    def open_count(self) -> int:
        with self._lock:
            return len(self._views)
