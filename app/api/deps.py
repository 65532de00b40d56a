"""Annotated dependencies: the app context, a store session, the current user and role checks.

ContextDep      the AppContext the lifespan built
DbDep           a SQLAlchemy Session (closed after the request; writers commit themselves)
CurrentUser     the authenticated user (401 without a valid token)
ClinicianUser   a clinician (403 for other roles)
AdminUser       a clinician with the admin right (accounts, the audit trail; 403 otherwise)
PatientReader   any role that may read the patient in the path: clinician and service every patient,
                patient only their own (403 otherwise)
SessionOperator a clinician or a service account (sessions: create, run, list, logs)
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Annotated

from fastapi import Depends, Path, Request
from fastapi.security import OAuth2PasswordBearer
from sqlalchemy.orm import Session

from app.api.context import AppContext
from app.core.errors import Forbidden, NotAuthenticated
from app.core.security import decode_token, password_stamp
from app.models.ids import ID_TEXT, MAX_ID
from app.store import audit_trail
from app.store.tables import User

PatientId = Annotated[int, ID_TEXT, Path(ge=1, le=MAX_ID, description="patient id")]
MapId = Annotated[int, ID_TEXT, Path(ge=1, le=MAX_ID, description="strain-map set id")]

bearer_scheme = OAuth2PasswordBearer(tokenUrl="/api/auth/token", auto_error=False)  # the token, or None
TOKEN_REQUIRED = "a bearer token is required: log in at POST /api/auth/token"
PASSWORD_CHANGE_REQUIRED = (
    "this account still has the one-time password the server made: change it first at PUT /api/users/me/password"
    " (the dashboard asks for a new one when you log in)"
)


def get_context(request: Request) -> AppContext:
    context: AppContext = request.app.state.context
    return context


ContextDep = Annotated[AppContext, Depends(get_context)]


def get_db(context: ContextDep) -> Iterator[Session]:
    with context.sessions() as db:
        yield db


DbDep = Annotated[Session, Depends(get_db)]


def user_from_token(
    context: AppContext, db: Session, token: str | None, password_change_pending_ok: bool = False
) -> User:
    """The active user a bearer token names; NotAuthenticated otherwise (also used by WebSocket routes).
    Forbidden for an account that must still change the password the server made, unless
    `password_change_pending_ok` (PUT /api/users/me/password only)."""
    if not token:
        raise NotAuthenticated(TOKEN_REQUIRED)
    claims = decode_token(token, context.secret)
    try:
        user_id = int(claims["sub"])
    except (TypeError, ValueError) as exc:
        raise NotAuthenticated("the token is invalid") from exc
    user = db.get(User, user_id)
    if user is None or not user.active:
        raise NotAuthenticated("the token's account no longer exists")
    if claims.get("pwd") != password_stamp(user.password_hash):
        raise NotAuthenticated("the password changed since this token was issued; log in again")
    if user.must_change_password and not password_change_pending_ok:
        raise Forbidden(PASSWORD_CHANGE_REQUIRED)
    audit_trail.set_actor(db, user)  # the author of what this session changes, in the audit trail
    return user


def get_current_user(context: ContextDep, db: DbDep, token: Annotated[str | None, Depends(bearer_scheme)]) -> User:
    return user_from_token(context, db, token)


CurrentUser = Annotated[User, Depends(get_current_user)]


def require_role(*roles: str) -> Callable[[User], User]:
    def check(user: CurrentUser) -> User:
        if user.role not in roles:
            raise Forbidden(f"role {user.role!r} may not do this; needs {' or '.join(roles)}")
        return user

    return check


ClinicianUser = Annotated[User, Depends(require_role("clinician"))]


def require_admin(user: CurrentUser) -> User:
    if user.role != "clinician" or not user.is_admin:
        raise Forbidden("only a clinician with the admin right may do this (accounts, the audit trail)")
    return user


AdminUser = Annotated[User, Depends(require_admin)]


def patient_reader(patient_id: PatientId, user: CurrentUser) -> User:
    if user.role == "patient" and user.patient_id != patient_id:
        raise Forbidden("a patient account may read only its own patient record")
    return user


PatientReader = Annotated[User, Depends(patient_reader)]


SessionId = Annotated[int, ID_TEXT, Path(ge=1, le=MAX_ID, description="session id")]
session_operator = require_role("clinician", "service")  # create, run, read any session
SessionOperator = Annotated[User, Depends(session_operator)]
