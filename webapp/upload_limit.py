"""An ASGI middleware that holds uploads to a size: a request to a limited path whose
Content-Length is over the limit is answered 413 before its body is read; one that sends
more than the limit without saying so (chunked) is cut off with 413 as it passes it."""

from __future__ import annotations

import json
from typing import Callable


class UploadTooLarge(Exception):
    pass


class UploadLimit:
    def __init__(self, app, paths: tuple[str, ...], limit_bytes: Callable[[], int]) -> None:
        self.app = app
        self.paths = paths
        self.limit_bytes = limit_bytes

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http" or scope.get("method") != "POST" or scope.get("path") not in self.paths:
            await self.app(scope, receive, send)
            return
        limit = self.limit_bytes()
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            await _too_large(send, limit)
            return
        seen = 0
        started = False

        async def counting_receive():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    raise UploadTooLarge
            return message

        async def tracking_send(message):
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counting_receive, tracking_send)
        except UploadTooLarge:
            if not started:
                await _too_large(send, limit)


async def _too_large(send, limit: int) -> None:
    body = json.dumps({"detail": f"the file is larger than the upload limit of {limit / 1e6:.0f} MB"}).encode()
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})
