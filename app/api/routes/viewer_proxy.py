"""The 3D view through the API: /api/sessions/{id}/viewer/ (viser's page) and its WebSocket, with the session's
access rules, and only while the 3D view shows that session.

viser serves its page and its WebSocket on one port, bound to 127.0.0.1 only (app.main.start_viewer); this
proxy is the only way to it from the network. Every request names a session and is authenticated like the
rest of the API: the bearer token in the Authorization header or, because an iframe cannot send headers,
`?token=` on the page, which then sets an HttpOnly, SameSite=Strict cookie scoped to this session's viewer path,
so the WebSocket that viser's client opens at the page's own URL (without the query) carries it. The user must
be allowed to read the session (a patient account: only its own); a WebSocket from another origin is refused
(the token, the origin check, the refusals and the relay: app.api.socket_relay, shared with the Foxglove proxy).
viser has one scene, that of the session whose telemetry came last (app.viewer3d); so a viewer is let in only
while the scene shows this session (or none yet), and is disconnected the moment it starts to show another.
"""

from __future__ import annotations

from typing import Annotated, Any

import httpx
from fastapi import APIRouter, Depends, Request, WebSocket
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import RedirectResponse, Response

from app.api.context import AppContext
from app.api.deps import MAX_ID, ContextDep, DbDep, user_from_token
from app.api.routes.sessions import readable
from app.api.security_headers import viewer_page_csp
from app.api.socket_relay import UPSTREAM, check_origin, open_upstream, refuse, relay, request_token
from app.core.errors import Conflict, NotFound, ServiceError

router = APIRouter(prefix="/api/sessions", tags=["viewer"])
COOKIE = "cuffguard_viewer"
# what is passed on from viser's HTTP answers (its page and files)
PASSED_HEADERS = ("content-type", "content-length", "content-encoding", "cache-control", "last-modified", "etag")


def _authorize(context: AppContext, viewer: Any, token: str | None, session_id: int) -> int:
    """The viewer's port, if the token's user may read session_id and the 3D view shows it (or nothing yet)."""
    with context.sessions() as db:
        user = user_from_token(context, db, token)
        if not 1 <= session_id <= MAX_ID:
            raise NotFound(f"no session {session_id}", field="session_id")
        readable(db, session_id, user)
    if viewer is None or viewer.port is None:
        raise Conflict("the server runs without the 3D view")
    shown = viewer.status()["session_id"]
    if shown not in (None, session_id):
        raise Conflict(f"the 3D view shows another session now, not session {session_id}")
    return int(viewer.port)


def _viewer_path(session_id: int) -> str:
    return f"/api/sessions/{session_id}/viewer"


@router.get("/{session_id}/viewer", include_in_schema=False)
def viewer_root(session_id: int, request: Request) -> RedirectResponse:
    """To the page with a trailing slash (its files are relative to it), the query kept."""
    query = f"?{request.url.query}" if request.url.query else ""
    return RedirectResponse(f"{_viewer_path(session_id)}/{query}", status_code=307)


def _page_token(request: Request, context: ContextDep, db: DbDep) -> tuple[str, bool]:
    """(the request's token, whether it came in the query): authenticated before the path is even parsed."""
    token, in_query = request_token(request.headers, request.query_params, request.cookies, COOKIE)
    user_from_token(context, db, token)
    assert token is not None
    return token, in_query


@router.get(
    "/{session_id}/viewer/{path:path}",
    responses={200: {"description": "viser's page or one of its files"}, 401: {}, 403: {}, 409: {}},
)
async def viewer_page(
    session_id: int, path: str, request: Request, auth: Annotated[tuple[str, bool], Depends(_page_token)]
) -> Response:
    """The 3D strain-sphere view of the session (viser's web client), for a user who may read the session, while
    the view shows it (409 otherwise). The bearer token as a header, or ?token= (then kept in a cookie for this
    path, so that the page's WebSocket is authenticated too)."""
    context: AppContext = request.app.state.context
    token, in_query = auth
    viewer = getattr(request.app.state, "viewer", None)
    port = await run_in_threadpool(_authorize, context, viewer, token, session_id)
    async with httpx.AsyncClient(timeout=10.0) as client:
        upstream = await client.get(f"http://{UPSTREAM}:{port}/{path}", headers={"accept-encoding": "identity"})
    headers = {k: v for k, v in upstream.headers.items() if k.lower() in PASSED_HEADERS}
    if upstream.headers.get("content-type", "").startswith("text/html"):  # its inline script, by its hash only
        headers["content-security-policy"] = viewer_page_csp(upstream.content)
    response = Response(upstream.content, status_code=upstream.status_code, headers=headers)
    if in_query and token:
        response.set_cookie(COOKIE, token, path=_viewer_path(session_id), httponly=True, samesite="strict",
                            secure=request.url.scheme == "https")  # fmt: skip
    return response


@router.websocket("/{session_id}/viewer")
@router.websocket("/{session_id}/viewer/")
async def viewer_socket(websocket: WebSocket, session_id: int) -> None:
    """viser's WebSocket, relayed both ways once authorized (as the page); refused with the API's status (401,
    403, 404, 409), and closed (1008) when the view starts to show another session, or once the token fails
    (checked again every second: the account deactivated, its password changed)."""
    context: AppContext = websocket.app.state.context
    viewer = getattr(websocket.app.state, "viewer", None)
    token, _ = request_token(websocket.headers, websocket.query_params, websocket.cookies, COOKIE)
    try:
        check_origin(websocket)
        port = await run_in_threadpool(_authorize, context, viewer, token, session_id)
    except ServiceError as exc:
        await refuse(websocket, exc)
        return
    upstream = await open_upstream(websocket, port)
    if upstream is None:
        return
    assert viewer is not None  # _authorize found it

    def shows_another() -> str | None:
        shown = viewer.status()["session_id"]
        return "the 3D view shows another session now" if shown not in (None, session_id) else None

    async def authorize() -> object:
        return await run_in_threadpool(_authorize, context, viewer, token, session_id)

    await relay(websocket, upstream, authorize, still_shown=shows_another)
