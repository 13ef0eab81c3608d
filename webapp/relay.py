"""A browser's websocket carried to a viser server on loopback, on the server's one port.

Viser runs its own websocket server (its own thread and event loop), bound to loopback on a
port only this process knows. `relay(ws, port)` accepts the browser's socket with the same
viser subprotocol and relays every message both ways until either side closes. viser's own
per-client buffering (pending updates to a property collapse to the latest) keeps a slow
browser from piling up memory here too: the relay sends as fast as the browser takes it and
holds at most one message in flight.
"""

from __future__ import annotations

import asyncio
import logging

import websockets
from fastapi import WebSocket
from starlette.websockets import WebSocketDisconnect

log = logging.getLogger("paperviz.live")

MAX_MESSAGE_BYTES = 8 * 1024 * 1024  # what a browser may send a scene (camera moves, clicks, uploads in chunks)


async def relay(ws: WebSocket, port: int | None) -> None:
    offered = ws.scope.get("subprotocols") or []
    protocol = next((p for p in offered if p.startswith("viser-v")), None)
    if port is None:
        await ws.close(code=1008, reason="this page has expired: reload it")
        return
    try:
        upstream = await websockets.connect(
            f"ws://127.0.0.1:{port}/", subprotocols=[protocol] if protocol else None, max_size=None,
            compression=None, open_timeout=10)
    except (OSError, websockets.InvalidHandshake, asyncio.TimeoutError) as err:
        log.error("relay: the scene server on loopback port %s did not answer: %s", port, err)
        await ws.close(code=1011, reason="the scene is not available")
        return
    await ws.accept(subprotocol=protocol)

    async def down() -> None:
        async for message in upstream:
            if isinstance(message, bytes):
                await ws.send_bytes(message)
            else:
                await ws.send_text(message)

    async def up() -> None:
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            if data is None:
                data = message.get("text")
            if data is None:
                continue
            if len(data) > MAX_MESSAGE_BYTES:
                await ws.close(code=1009, reason="message too big")
                return
            await upstream.send(data)

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        await upstream.close()
        try:
            await ws.close()
        except (RuntimeError, WebSocketDisconnect):
            pass  # already closed by the browser
