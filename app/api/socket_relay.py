"""A WebSocket of the API relayed to a loopback-only server, authenticated like the rest of the API.

Shared by the 3D view's proxy (viser: app/api/routes/viewer_proxy.py) and the live Foxglove proxy
(foxglove-sdk's server: app/api/routes/foxglove_proxy.py). What both do:
- the token: the bearer token in the Authorization header, else `?token=` (a browser's WebSocket and Foxglove's
  app cannot send headers), else a cookie the route names (the 3D view's; the Foxglove relay names none);
- a WebSocket opened by a page of another origin is refused (cross-site WebSocket hijacking: such a page would
  otherwise borrow the browser's cookie), but for the origins the route allows: none for the 3D view, whose
  socket takes its cookie; Settings.foxglove_origins for the Foxglove relay, which takes no cookie, so that a page
  there can only connect with a token it was given (docs/security.md, "The session live in Foxglove");
- a refusal is an HTTP answer to the upgrade, with the API's status and {"detail": ...} (401 no or a bad token,
  403 not allowed, 404 no such session, 409 not now: app.api.errors; 503 when the loopback server is not up, or
  not yet: a client may retry; 502 when it refuses the upgrade), or a close (1008) on a server without
  WebSocket denial responses;
- once accepted, the upstream's subprotocol is passed through, messages are relayed both ways, and the
  authorization is checked again every RECHECK_S (an account deactivated or its password changed is cut off).
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable, Callable, Collection
from typing import Any

from fastapi import WebSocket
from fastapi.responses import JSONResponse
from websockets.asyncio.client import ClientConnection
from websockets.asyncio.client import connect as ws_connect
from websockets.exceptions import ConnectionClosed

from app.api.errors import service_status
from app.core.errors import Conflict, ServiceError

UPSTREAM = "127.0.0.1"
RECHECK_S = 1.0  # an open relayed WebSocket checks its authorization this often, in s
MAX_MESSAGE_BYTES = 50 * 1024 * 1024  # the largest upstream message relayed


def request_token(headers: Any, query: Any, cookies: Any = None, cookie: str | None = None) -> tuple[str | None, bool]:
    """(the bearer token of a request, whether it came in the query): the header, ?token=, or the cookie named
    `cookie` of `cookies` (none unless both are given)."""
    header = headers.get("authorization", "")
    if header.startswith("Bearer "):
        return header.removeprefix("Bearer ").strip(), False
    if query.get("token"):
        return str(query.get("token")), True
    return (cookies.get(cookie) if cookies is not None and cookie else None), False


def check_origin(websocket: WebSocket, allowed: Collection[str] = (), hint: str = "") -> None:
    """Conflict for a WebSocket opened by a page of another origin than the server's and those `allowed` (as
    app.core.origins.parse_origin writes them); no Origin header (not a browser): allowed. `hint`: what the
    refusal adds (how an admin allows an origin)."""
    origin, host = websocket.headers.get("origin"), websocket.headers.get("host", "")
    if origin is None or origin.split("://", 1)[-1] == host or origin.strip().lower() in allowed:
        return
    raise Conflict(f"a WebSocket from another origin ({origin[:100]}){hint}")


def requested_protocols(websocket: WebSocket) -> list[str]:
    return [p.strip() for p in websocket.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]


async def refuse(websocket: WebSocket, exc: ServiceError) -> None:
    """Answer the upgrade with the API's status for exc (as an HTTP route would)."""
    await deny(websocket, service_status(exc), exc.message)


async def deny(websocket: WebSocket, status: int, message: str) -> None:
    """Answer the upgrade with an HTTP status and {"detail": message}, or close it (1008) where the server
    cannot answer an upgrade with a response."""
    if "websocket.http.response" in websocket.scope.get("extensions", {}):
        headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
        await websocket.send_denial_response(JSONResponse({"detail": message}, status, headers=headers))
    else:
        await websocket.close(code=1008, reason=message[:120])


async def open_upstream(websocket: WebSocket, port: int, path: str = "/") -> ClientConnection | None:
    """The upstream WebSocket on 127.0.0.1:port with the client's subprotocols, or None (the client is told:
    503 when nothing listens there, 502 when it refuses the upgrade)."""
    protocols = requested_protocols(websocket)
    try:
        return await ws_connect(
            f"ws://{UPSTREAM}:{port}{path}",
            subprotocols=protocols or None,  # type: ignore[arg-type]
            max_size=MAX_MESSAGE_BYTES,
            compression=None,
            open_timeout=10,
        )
    except (OSError, TimeoutError) as exc:
        await deny(websocket, 503, f"not reachable (not up, or not yet): {exc}")
        return None
    except Exception as exc:  # the upstream refused the upgrade (websockets' InvalidStatus, InvalidHandshake)
        await deny(websocket, 502, f"refused the connection: {exc}")
        return None


async def relay(
    websocket: WebSocket,
    upstream: ClientConnection,
    authorize: Callable[[], Awaitable[object]],
    still_shown: Callable[[], str | None] | None = None,
) -> None:
    """Accept with the upstream's subprotocol and relay both ways until either side ends. authorize() raises
    ServiceError once the client may no longer see it (checked every RECHECK_S); still_shown(), before each
    upstream message, a reason to close (1008), or None."""
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def to_client() -> None:
        async for message in upstream:
            if still_shown is not None and (reason := still_shown()) is not None:
                await websocket.close(code=1008, reason=reason[:120])
                return
            if isinstance(message, bytes):
                await websocket.send_bytes(message)
            else:
                await websocket.send_text(message)

    async def to_upstream() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))

    async def still_authorized() -> None:
        while True:
            await asyncio.sleep(RECHECK_S)
            try:
                await authorize()
            except ServiceError as exc:
                await websocket.close(code=1008, reason=exc.message[:120])
                return

    tasks = [
        asyncio.create_task(to_client()),
        asyncio.create_task(to_upstream()),
        asyncio.create_task(still_authorized()),
    ]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    except ConnectionClosed:
        pass
    finally:
        for task in tasks:
            task.cancel()
        with contextlib.suppress(Exception):
            await upstream.close()
        with contextlib.suppress(Exception):
            await websocket.close()
