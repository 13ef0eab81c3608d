"""Who may connect: an ASGI middleware that checks the `Origin` a browser names against the
allowed origins, and refuses uploads before their body is read when uploads are off.

A browser names the page a request comes from in `Origin` on every websocket handshake and
every POST, PUT, PATCH and DELETE, so those are checked; a foreign origin gets 403 with a
sentence (for a websocket, at the handshake). A request without `Origin` is not a browser
page's (curl, CI, a test client) and passes: the origin check stops other web pages from
using a visitor's browser against the server, it is not authentication.

GET and HEAD are not checked: they change nothing a foreign page could abuse (the server
sends no CORS headers, so a foreign page cannot read the answer), and a check there would
not stop anything, since links, images and frames send GETs without an `Origin`.

Allowed origins: `Settings.allowed_origins` when set (behind a reverse proxy: the public
origin, e.g. `https://paper.example.org`); otherwise the server's own, the scheme and `Host`
of the request itself. On a loopback host (the default, 127.0.0.1) the server's own is a
loopback name only (`localhost`, `127.0.0.1`, `[::1]`), so a web page whose DNS name is
made to point at 127.0.0.1 (DNS rebinding) is still foreign. See docs/security.md.
"""

from __future__ import annotations

import ipaddress
import json
from urllib.parse import urlsplit

from webapp.config import Settings

CHECKED_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
DEFAULT_PORTS = {"http": 80, "https": 443}
WEB_SCHEMES = {"http": "http", "https": "https", "ws": "http", "wss": "https"}
UPLOAD_PATH = "/api/sessions"

Origin = tuple[str, str, int]  # scheme, host (lower case, no brackets), port


def parse_origin(value: str) -> Origin | None:
    """scheme://host[:port] as a comparable triple; None for anything else ("null", a path…)."""
    try:
        parts = urlsplit(value.strip())
        scheme = WEB_SCHEMES.get(parts.scheme.lower())
        host = parts.hostname
        port = parts.port
    except ValueError:
        return None
    if scheme is None or not host or parts.path not in ("", "/") or parts.query or parts.username:
        return None
    return scheme, host.lower(), port or DEFAULT_PORTS[scheme]


def is_loopback(host: str) -> bool:
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class OriginGuard:
    """Refuses (403) a browser request or websocket from an origin that is not allowed, and an
    upload when uploads are turned off; passes everything else to app unchanged."""

    def __init__(self, app, settings: Settings) -> None:
        self.app = app
        self.settings = settings
        self.configured = [o for o in (parse_origin(v) for v in settings.allowed_origins) if o is not None]

    async def __call__(self, scope, receive, send) -> None:
        kind = scope["type"]
        checked = kind == "websocket" or (kind == "http" and scope.get("method") in CHECKED_METHODS)
        if checked:
            origin = _header(scope, b"origin")
            if origin is not None and not self.allows(origin, scope):
                await _refuse(scope, receive, send, self.refusal(origin))
                return
        if (kind == "http" and scope.get("method") == "POST" and scope.get("path") == UPLOAD_PATH
                and not self.settings.allow_uploads):
            await _refuse(scope, receive, send, "uploads are turned off on this server")
            return
        await self.app(scope, receive, send)

    def allows(self, origin: str, scope) -> bool:
        parsed = parse_origin(origin)
        if parsed is None:
            return False
        if self.configured:
            return parsed in self.configured
        own = self.own_origin(scope)
        return own is not None and parsed == own

    def own_origin(self, scope) -> Origin | None:
        """The origin a page served by this very request's host would have; None when that host
        is not one the server's own pages may come from (a DNS name on a loopback server)."""
        host = _header(scope, b"host")
        if host is None:
            return None
        own = parse_origin(f"{scope.get('scheme', 'http')}://{host}")
        if own is None:
            return None
        if is_loopback(self.settings.host) and not is_loopback(own[1]):
            return None
        return own

    def refusal(self, origin: str) -> str:
        allowed = ", ".join(self.settings.allowed_origins) if self.configured else "its own origin only"
        return (f"requests from the origin {origin!r} are not allowed on this server (it accepts {allowed}); "
                "set PAPERVIZ_ALLOWED_ORIGINS to the origin your pages are served from")


def _header(scope, name: bytes) -> str | None:
    for key, value in scope.get("headers") or []:
        if key == name:
            return value.decode("latin-1")
    return None


async def _refuse(scope, receive, send, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if scope["type"] == "http":
        await send({"type": "http.response.start", "status": 403, "headers": headers})
        await send({"type": "http.response.body", "body": body})
        return
    message = await receive()
    if message["type"] != "websocket.connect":
        return
    if "websocket.http.response" in (scope.get("extensions") or {}):
        await send({"type": "websocket.http.response.start", "status": 403, "headers": headers})
        await send({"type": "websocket.http.response.body", "body": body})
    else:  # a server without the extension answers a close before accept with 403
        await send({"type": "websocket.close", "code": 1008, "reason": detail[:120]})
