"""The session live in Foxglove through the API: the WebSocket /api/sessions/{id}/foxglove, relayed to the
session's own foxglove-sdk server (controller.control.log_live, on 127.0.0.1 only), with the session's access
rules.

A server started with --foxglove-live (CUFFGUARD_FOXGLOVE_LIVE=1) gives each session it launches a free loopback
port (its config's `foxglove_port`); the session's log writer serves the log's topics there. This relay is the only
way to it from the network: Foxglove's app opens ws(s)://SERVER/api/sessions/{id}/foxglove?token=TOKEN (it cannot
send headers; a script can send the bearer header instead) with the subprotocol foxglove-sdk speaks
(foxglove.sdk.v1), passed through both ways. Refused before the upgrade with the API's status: 401 without a
valid token, 403 for a user who may not read the session (a patient account: only its own), 404 for no such
session, 409 for a session not served live or not running, or for a page of an origin other than the server's
own and those of Settings.foxglove_origins (by default Foxglove's web app, https://app.foxglove.dev). The token
is taken from the header or the query only, never from a cookie, so a page of an allowed origin can connect only
with a token its user gave it. Once open, the token is checked again every second and the socket closed (1008)
when it fails. The token, origin check, refusals and relay: app.api.socket_relay, shared with the 3D view's
proxy.
"""

from __future__ import annotations

from fastapi import APIRouter, WebSocket
from fastapi.concurrency import run_in_threadpool

from app.api.context import AppContext
from app.api.deps import MAX_ID, user_from_token
from app.api.routes.sessions import readable
from app.api.socket_relay import check_origin, open_upstream, refuse, relay, request_token
from app.core.errors import Conflict, NotFound, ServiceError
from app.models.sessions import ACTIVE
from app.store.sessions import foxglove_port

router = APIRouter(prefix="/api/sessions", tags=["foxglove"])
ORIGIN_HINT = "; an admin can allow it: CUFFGUARD_FOXGLOVE_ORIGINS (cuffguard serve --foxglove-origins)"


def _authorize(context: AppContext, token: str | None, session_id: int) -> int:
    """The session's live Foxglove port, if the token's user may read session_id and it runs, served live."""
    with context.sessions() as db:
        user = user_from_token(context, db, token)
        if not 1 <= session_id <= MAX_ID:
            raise NotFound(f"no session {session_id}", field="session_id")
        row = readable(db, session_id, user)
        port = foxglove_port(row)
        if port is None:
            raise Conflict(f"session {session_id} is not served live to Foxglove (started without --foxglove-live)")
        if row.status not in ACTIVE:
            log = f"/api/sessions/{session_id}/log"
            raise Conflict(f"session {session_id} is {row.status}: live only while it runs (its log: {log})")
    return port


@router.websocket("/{session_id}/foxglove")
async def foxglove_socket(websocket: WebSocket, session_id: int) -> None:
    """The session's live Foxglove WebSocket (subprotocol foxglove.sdk.v1), relayed both ways once authorized."""
    context: AppContext = websocket.app.state.context
    # the header or ?token=, never a cookie: a page of an allowed origin has no credential of the browser to borrow
    token, _ = request_token(websocket.headers, websocket.query_params)
    try:
        check_origin(websocket, context.settings.foxglove_origins, ORIGIN_HINT)
        port = await run_in_threadpool(_authorize, context, token, session_id)
    except ServiceError as exc:
        await refuse(websocket, exc)
        return
    upstream = await open_upstream(websocket, port)
    if upstream is None:
        return

    async def authorize() -> object:
        return await run_in_threadpool(_authorize, context, token, session_id)

    await relay(websocket, upstream, authorize)
