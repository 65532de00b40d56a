"""Sessions: create, list, read, and run them (start, pause, resume, stop, a new threshold). The supervisor
(app/sessions/supervisor.py) runs each as its own control process. Pause, resume, stop and a running session's
new threshold are in app/api/routes/session_safety.py (the safety lane)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status

from app.api.deps import MAX_ID, ContextDep, CurrentUser, DbDep, SessionId, SessionOperator
from app.core.errors import Forbidden
from app.models.ids import ID_TEXT
from app.models.sessions import SessionCreate, SessionPublic
from app.store import sessions
from app.store.tables import SessionRecord, User

router = APIRouter(prefix="/api/sessions", tags=["sessions"])


def readable(db: DbDep, session_id: int, user: User) -> SessionRecord:
    """The session, if `user` may read it: clinician and service any, a patient only their own (403)."""
    row = sessions.get_session(db, session_id)
    if user.role == "patient" and user.patient_id != row.patient_id:
        raise Forbidden("a patient account may read only its own sessions")
    return row


@router.post("", response_model=SessionPublic, status_code=status.HTTP_201_CREATED)
def create_session(data: SessionCreate, user: SessionOperator, context: ContextDep, db: DbDep) -> SessionPublic:
    """Create a session (status `created`; start it at POST /api/sessions/{id}/start). Defaults: the patient's
    newest strain maps and current threshold; the patient's range of motion always applies. Backend `mujoco`
    only (`fri`: 422, not available yet)."""
    s = context.settings
    return sessions.to_public(
        sessions.create_session(
            db, s.data_dir, s.maps_dir, data, user.username, s.fri_robot, s.log_patient_name, s.timezone
        )
    )


@router.get("", response_model=list[SessionPublic])
def list_sessions(
    user: CurrentUser, db: DbDep, patient_id: Annotated[int | None, ID_TEXT, Query(ge=1, le=MAX_ID)] = None
) -> list[SessionPublic]:
    """Every session (or one patient's), oldest first, with the log's summary once a session has ended. A
    patient account: its own patient's only (another patient_id: 403)."""
    if user.role == "patient":
        if user.patient_id is None or patient_id not in (None, user.patient_id):
            raise Forbidden("a patient account may read only its own sessions")
        patient_id = user.patient_id
    return [sessions.to_public(r, r.summary) for r in sessions.list_sessions(db, patient_id)]


@router.get("/{session_id}", response_model=SessionPublic)
def read_session(session_id: SessionId, user: CurrentUser, db: DbDep) -> SessionPublic:
    """Status: created | running | paused | stopping | finished | failed | safe_state, the reason, the times;
    `unresponsive` when a running session has sent no telemetry for a few seconds."""
    row = readable(db, session_id, user)
    return sessions.to_public(row, row.summary)


@router.delete(
    "/{session_id}", status_code=status.HTTP_204_NO_CONTENT, responses={409: {"description": "it has started"}}
)
def delete_session(session_id: SessionId, _: SessionOperator, db: DbDep) -> None:
    """Delete a session that never started (status `created`, e.g. one refused at start because the robot was
    busy). A session that has started keeps its record and its log: 409."""
    sessions.delete_unstarted(db, session_id)


@router.post("/{session_id}/start", response_model=SessionPublic, responses={409: {"description": "busy"}})
def start_session(session_id: SessionId, _: SessionOperator, context: ContextDep, db: DbDep) -> SessionPublic:
    """Launch the control process. 409 if the session is not `created` or its robot runs another session."""
    row = sessions.get_session(db, session_id)
    context.supervisor.launch(db, row)
    return sessions.to_public(row)
