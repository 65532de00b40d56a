"""What a session produces: its MCAP log (streamed download), the log's summary, and live telemetry over a
WebSocket."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse

from app.api.context import AppContext
from app.api.deps import MAX_ID, ContextDep, CurrentUser, DbDep, SessionId, SessionOperator, user_from_token
from app.api.routes.sessions import readable
from app.core.errors import Conflict, NotFound, ServiceError
from app.models.session_view import SessionView
from app.models.sessions import ENDED
from app.sessions.outcome import log_summary
from app.store import sessions
from app.store.session_view import session_view

router = APIRouter(prefix="/api/sessions", tags=["sessions"])
CHUNK = 1 << 20
MCAP_MEDIA_TYPE = "application/octet-stream"


def _log(context: AppContext, row_id: int, status: str) -> Path:
    path = sessions.log_path(context.settings.data_dir, row_id)
    if status == "created" or not path.is_file():
        raise Conflict(f"session {row_id} has no log yet ({status})")
    return path


def _read(path: Path, size: int) -> Iterator[bytes]:
    with open(path, "rb") as f:
        while size > 0 and (chunk := f.read(min(CHUNK, size))):
            size -= len(chunk)
            yield chunk


@router.get(
    "/{session_id}/log",
    response_class=StreamingResponse,
    responses={200: {"content": {MCAP_MEDIA_TYPE: {}}, "description": "the session's MCAP log"}, 409: {}},
)
def download_log(session_id: SessionId, _: SessionOperator, context: ContextDep, db: DbDep) -> StreamingResponse:
    """The MCAP log (session-<id>.mcap). Of a running session: the part written so far (the complete chunks
    are readable; `controller.control.log_reader` reads such files)."""
    row = sessions.get_session(db, session_id)
    path = _log(context, row.id, row.status)
    size = path.stat().st_size
    headers = {"Content-Disposition": f'attachment; filename="session-{row.id}.mcap"', "Content-Length": str(size)}
    return StreamingResponse(_read(path, size), media_type=MCAP_MEDIA_TYPE, headers=headers)


@router.get("/{session_id}/summary", responses={409: {"description": "no log yet"}})
def session_summary(session_id: SessionId, user: CurrentUser, context: ContextDep, db: DbDep) -> dict[str, Any]:
    """The log in figures (controller.control.log_reader.summarize): duration, ticks, deadline misses, time
    unsafe, maximum strain and shoulder torques, range of motion covered, safe-state entries, stop reason;
    `complete` false while the session runs (the log so far)."""
    row = readable(db, session_id, user)
    if row.summary is not None:
        return row.summary
    summary = log_summary(_log(context, row.id, row.status), row.id)
    if summary is None:
        raise Conflict(f"session {row.id}'s log has no data yet")
    return summary


@router.get("/{session_id}/view", response_model=SessionView, responses={409: {"description": "maps gone"}})
async def view(session_id: SessionId, user: CurrentUser, db: DbDep) -> SessionView:
    """What the patient view draws: the session's strain maps (max over tendons, percent, 0.01 % steps) and
    the zones its current threshold gives, per AR map (the control process's own zone computation). Fetch it
    again when the telemetry's `zones_version` changes (a threshold change)."""
    row = readable(db, session_id, user)
    return await run_in_threadpool(session_view, row)


RECHECK_S = 1.0  # the live stream checks its token (and the session's state) this often, in s


def _status(context: AppContext, token: str | None, session_id: int) -> str:
    with context.sessions() as db:
        user = user_from_token(context, db, token)
        return readable(db, session_id, user).status


@router.websocket("/{session_id}/live")
async def session_live(websocket: WebSocket, session_id: int) -> None:
    """The control process's telemetry, one JSON text message per datagram (50 Hz of session time): t (s),
    state, alpha and alpha_ref ([AR, PE, SE] deg), unsafe, reason, map_index, strain (%), strain_tendons and
    threshold_tendons (% per tendon), tau_shoulder (Nm, the guidance torque), force (N, base frame),
    zones_version. May connect before the start; closed (1000) when the session has ended.
    The bearer token as a header or ?token=; refused (1008) without one, or for a session the caller may not
    read, or one that does not exist. A slow client loses the oldest messages, never slows the session. The token
    is checked again every second: closed (1008) once it fails (the account deactivated, its password changed)."""
    context: AppContext = websocket.app.state.context
    header = websocket.headers.get("authorization", "")
    token = header.removeprefix("Bearer ").strip() or websocket.query_params.get("token")
    try:
        if not 1 <= session_id <= MAX_ID:
            raise NotFound(f"no session {session_id}", field="session_id")
        state = await run_in_threadpool(_status, context, token, session_id)
    except ServiceError as exc:
        await websocket.close(code=1008, reason=exc.message[:120])
        return
    await websocket.accept()
    if state in ENDED:
        await websocket.close(code=1000)
        return
    sub = context.supervisor.subscribe(session_id)
    checked = time.monotonic()
    try:
        while True:
            try:
                message: str | None = await asyncio.wait_for(sub.queue.get(), timeout=RECHECK_S)
            except TimeoutError:
                message = None
            if message is None or time.monotonic() - checked >= RECHECK_S:
                # the token again, each second even while telemetry flows: a deactivated account is cut off
                checked = time.monotonic()
                if await run_in_threadpool(_status, context, token, session_id) in ENDED:
                    break
            if message is not None:
                await websocket.send_text(message)
        await websocket.close(code=1000)
    except ServiceError as exc:  # the token no longer valid (account deactivated, password changed)
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await websocket.close(code=1008, reason=exc.message[:120])
    except (WebSocketDisconnect, RuntimeError):
        return
    finally:
        context.supervisor.unsubscribe(session_id, sub)
