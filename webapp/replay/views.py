"""The open replay pages: a link's state parked under a token, and a viser server of its own
for each page once its websocket comes.

A replay page's link names what it shows (`/replay?a=ID&b=ID&t=1.39&align=trigger`), and
viser's websocket tells the server nothing of the page's URL. So a GET of /replay parks the
link's state under a random token and nothing else; its page opens its websocket at
/replay/ws/<token>, which claims the token: only then is a viser server started for it (on
loopback, port 0, carried by the relay), whose client gets a page built from the state. The
view is shut down when that socket closes.

Why a server per page and not one shared by all pages: measured here, a viser server costs
0.06 MB of RSS and 23 ms to start, against ≈8 MB for the page itself; its own event loop
and callback pool keep one page's slow callbacks (an export, a fit) from holding up the
others; and a shared server could tell its clients apart by their URL only through viser's
private connection table (upstream viser has no such table).

No anonymous client can keep the others out: a parked token holds a place for PENDING_S
only (a GET that never connects holds nothing after that, though its page may still claim
it within FORGET_S if there is room then, for a slow network); one address may hold at most
`per_address` pages, open or opening; the server at most `cap`.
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

PENDING_S = 5.0  # a GET's state holds a place this long for its websocket
FORGET_S = 60.0  # after that, its page may still claim it (if there is room) until this
MAX_PAGES = 100  # pages open or opening on the server at once: a class of 30 thrice over
MAX_PAGES_PER_ADDRESS = 40  # of them, from one address: a class behind one NAT fits
MAX_PARKED = 1000  # tokens remembered past PENDING_S at most (the oldest are forgotten first)
_STARTING = threading.Lock()


class TooManyViews(Exception):
    """A page refused: too many are open or opening, from this address (status 429) or on
    the server (503); the message says which and what to do."""

    def __init__(self, message: str, status: int) -> None:
        self.status = status
        super().__init__(message)


@dataclass
class View:
    token: str
    state: dict
    address: str
    opened_s: float  # the clock's time of the GET
    claimed: bool = False  # its page's websocket came (a token is claimed once)
    server: viser.ViserServer | None = None  # started once claimed
    pages: dict[int, Any] = field(default_factory=dict)

    def holds_place(self, now: float) -> bool:
        return self.claimed or now - self.opened_s < PENDING_S


class ReplayViews:
    """make_page(client, state, view) builds the page for the client of a view's server;
    clock: the monotonic time in s (a test's own clock)."""

    def __init__(self, make_page: Callable[[viser.ClientHandle, dict, View], Any], cap: int = MAX_PAGES,
                 per_address: int = MAX_PAGES_PER_ADDRESS, clock: Callable[[], float] = time.monotonic) -> None:
        self.make_page = make_page
        self.cap = cap
        self.per_address = per_address
        self.clock = clock
        self._views: dict[str, View] = {}
        self._lock = threading.Lock()

    def open(self, state: dict, address: str) -> str:
        """Park a link's state for a page at `address`: its token. Raises TooManyViews."""
        with self._lock:
            now = self.clock()
            self._forget(now)
            self._check_room(address, now)
            token = secrets.token_urlsafe(16)
            self._views[token] = View(token, dict(state), address, now)
        return token

    def port(self, token: str) -> int | None:
        """Claim token (once): start its view's server; the loopback port to carry the page's
        websocket to. None for a token that is unknown, forgotten or claimed already; raises
        TooManyViews for a late claim that finds no room."""
        with self._lock:
            now = self.clock()
            self._forget(now)
            view = self._views.get(token)
            if view is None or view.claimed:
                return None
            if not view.holds_place(now):  # a slow page: it needs a place again
                del self._views[token]
                self._check_room(view.address, now)
                self._views[token] = view
            view.claimed = True
        # Its banner names a port users must not use; sys.stdout is the process's, so one at a time.
        with _STARTING, contextlib.redirect_stdout(io.StringIO()):
            server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        server.on_client_connect(lambda client: self._connect(view, client))
        server.on_client_disconnect(lambda client: self._disconnect(view, client))
        with self._lock:
            closed = self._views.get(token) is not view  # shut down while its server started
            view.server = server
        if closed:
            server.stop()
            return None
        return server.get_port()

    def _check_room(self, address: str, now: float) -> None:
        held = [v for v in self._views.values() if v.holds_place(now)]
        mine = sum(v.address == address for v in held)
        if mine >= self.per_address:
            raise TooManyViews(f"{mine} replay pages are open or opening from your address, the most one address "
                               f"may have: close one (a page that never connected frees its place within "
                               f"{PENDING_S:.0f} s) and reload this page", 429)
        if len(held) >= self.cap:
            raise TooManyViews(f"the server has {len(held)} replay pages open, the most it takes: "
                               "reload this page when some have closed", 503)

    def _forget(self, now: float) -> None:
        """Drop tokens no page claimed within FORGET_S, and the oldest unclaimed ones past
        MAX_PARKED (under the lock)."""
        unclaimed = [v for v in self._views.values() if not v.holds_place(now)]
        unclaimed.sort(key=lambda v: v.opened_s)
        for i, v in enumerate(unclaimed):
            if now - v.opened_s > FORGET_S or len(unclaimed) - i > MAX_PARKED:
                del self._views[v.token]

    def _connect(self, view: View, client: viser.ClientHandle) -> None:
        try:
            view.pages[client.client_id] = self.make_page(client, view.state, view)
        except Exception:
            log.exception("replay: could not build the page")

    def _disconnect(self, view: View, client: viser.ClientHandle) -> None:
        page = view.pages.pop(client.client_id, None)
        if page is not None:
            page.close()
        if not view.pages:  # its server cannot stop itself from its own callback pool
            threading.Thread(target=self.close_view, args=(view.token,), daemon=True).start()

    def close_view(self, token: str) -> None:
        """Shut a view down (its page's socket closed): its pages closed, its server stopped."""
        with self._lock:
            view = self._views.pop(token, None)
            server = view.server if view is not None else None
        if view is None:
            return
        for page in list(view.pages.values()):
            page.close()
        if server is not None:  # (one still starting is stopped by port())
            server.stop()

    def close(self) -> None:
        with self._lock:
            tokens = list(self._views)
        for t in tokens:
            self.close_view(t)

    @property
    def open_count(self) -> int:
        """Pages open or opening (holding a place)."""
        with self._lock:
            now = self.clock()
            return sum(v.holds_place(now) for v in self._views.values())
