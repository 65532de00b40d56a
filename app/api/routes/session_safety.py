"""POST /api/sessions/{id}/pause, /resume and /stop in the safety lane: they never wait behind logins or other
requests.

A route FastAPI runs as `def` (and every `def` dependency: the store session, the token check) takes a worker of
the shared thread pool; 40 logins at once took them all, and a Stop waited 6.9 s. These two routes are `async`,
take nothing from the shared pool (their only dependencies are the path, the request and the bearer token, read
on the event loop), and run their work (the token's account and role, the command, the status) on the app's
safety lane (AppContext.safety_lane: two threads of their own). The checks are the same functions the other
routes' dependencies call: get_current_user, then the session operator's role check.

A running session's new threshold (PUT /api/sessions/{id}/threshold) is a safety change too (a lowered threshold
widens the zones the patient is guided out of), so it is here as well. FastAPI validates a body after the
route's dependencies and before its endpoint: the role check is therefore an async dependency that runs in the
lane (`_lane_operator`), so that a patient's or an anonymous client's body, malformed or not, gets its 403 or 401
first, as on every other route; the endpoint then checks again in the lane with the change (the account may have
been deactivated in between). Logins no longer take the shared pool's workers (app/core/password_pool.py).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Annotated

from fastapi import APIRouter, Depends, Request
from sqlalchemy.orm import Session

from app.api.context import AppContext
from app.api.deps import SessionId, bearer_scheme, get_current_user, session_operator
from app.models.sessions import SessionPublic
from app.models.threshold import ThresholdBase
from app.sessions.supervisor import SessionSupervisor
from app.store import sessions
from app.store.tables import SessionRecord
from controller.control.commands import Command

router = APIRouter(prefix="/api/sessions", tags=["sessions"])


Action = Callable[[SessionSupervisor, Session, SessionRecord], None]


def _run(context: AppContext, token: str | None, session_id: int, action: Action) -> SessionPublic:
    with context.sessions() as db:
        session_operator(get_current_user(context, db, token))
        row = sessions.get_session(db, session_id)
        action(context.supervisor, db, row)
        return sessions.to_public(row)


async def _in_lane(request: Request, token: str | None, session_id: int, action: Action) -> SessionPublic:
    context: AppContext = request.app.state.context
    loop = asyncio.get_running_loop()
    return await loop.run_in_executor(context.safety_lane, _run, context, token, session_id, action)


def _command(command: Command) -> Action:
    return lambda supervisor, db, row: supervisor.command(db, row, command)


Token = Annotated[str | None, Depends(bearer_scheme)]


def _check_operator(context: AppContext, token: str | None) -> None:
    with context.sessions() as db:
        session_operator(get_current_user(context, db, token))


async def _lane_operator(request: Request, token: Token) -> None:
    """401/403 before the body is validated (a dependency), checked on the safety lane, not the shared pool."""
    context: AppContext = request.app.state.context
    await asyncio.get_running_loop().run_in_executor(context.safety_lane, _check_operator, context, token)


@router.post("/{session_id}/pause", response_model=SessionPublic, responses={409: {"description": "not running"}})
async def pause_session(session_id: SessionId, request: Request, token: Token) -> SessionPublic:
    """Hold the arm's pose (high stiffness) without ending the session."""
    return await _in_lane(request, token, session_id, _command(Command.PAUSE))


@router.post("/{session_id}/stop", response_model=SessionPublic, responses={409: {"description": "not active"}})
async def stop_session(session_id: SessionId, request: Request, token: Token) -> SessionPublic:
    """End the session: the control process holds the pose for its hold time, closes the log and exits
    (status `stopping`, then `finished`)."""
    return await _in_lane(request, token, session_id, _command(Command.STOP))


@router.post("/{session_id}/resume", response_model=SessionPublic, responses={409: {"description": "not paused"}})
async def resume_session(session_id: SessionId, request: Request, token: Token) -> SessionPublic:
    """Back to patient-led motion."""
    return await _in_lane(request, token, session_id, _command(Command.RESUME))


@router.put(
    "/{session_id}/threshold",
    response_model=SessionPublic,
    responses={409: {"description": "not active"}},
    dependencies=[Depends(_lane_operator)],
)
async def change_threshold(
    session_id: SessionId, threshold: ThresholdBase, request: Request, token: Token
) -> SessionPublic:
    """A new threshold for the running (or paused) session: the control process computes its zones off the
    loop and fades the new safety field in over 1 s. The patient's own threshold (and its history) is set at
    PUT /api/patients/{id}/threshold."""

    def change(supervisor: SessionSupervisor, db: Session, row: SessionRecord) -> None:
        supervisor.set_threshold(db, row, threshold)

    return await _in_lane(request, token, session_id, change)
