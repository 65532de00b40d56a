"""POST /api/auth/token: username and password (form, as OAuth2 clients send them, or JSON) -> bearer token.

Each login passes the limits first (AppContext.logins, app/core/login_limits.py: 429 with Retry-After for a
locked account or a blocked address, before any hashing), then argon2 in the password pool
(app/core/password_pool.py), never in the shared thread pool. A clinician lists and lifts lockouts at
/api/auth/lockouts; every login, failed login, lockout and lifted lockout is in the audit trail (GET /api/audit;
lockouts also in DATA/audit.jsonl, app/core/audit.py)."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from fastapi import APIRouter, Path, Request, status
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, Field, ValidationError
from sqlalchemy.orm import Session

from app.api.deps import ClinicianUser, ContextDep, DbDep
from app.core.audit import audit
from app.core.errors import NotAuthenticated, NotFound
from app.core.security import create_token, password_stamp
from app.models.users import LoginRequest, Token
from app.store import audit_trail
from app.store.audit_trail import SERVER, Entry
from app.store.tables import User
from app.store.users import authenticate

router = APIRouter(prefix="/api/auth", tags=["auth"])

_LOGIN_SCHEMA = LoginRequest.model_json_schema()
_BODY = {
    "required": True,
    "content": {
        "application/x-www-form-urlencoded": {"schema": _LOGIN_SCHEMA},
        "application/json": {"schema": _LOGIN_SCHEMA},
    },
}


async def _credentials(request: Request) -> LoginRequest:
    content_type = request.headers.get("content-type", "")
    raw: Any
    try:
        if content_type.startswith("application/json"):
            raw = await request.json()
        else:
            raw = {k: v for k, v in (await request.form()).items() if isinstance(v, str)}
    except Exception as exc:  # malformed JSON or form
        err = {"loc": ("body",), "msg": f"the body is not valid JSON or form data: {exc}", "type": "value_error"}
        raise RequestValidationError([err]) from exc
    try:
        return LoginRequest.model_validate(raw)
    except ValidationError as exc:
        raise RequestValidationError([{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]) from exc


def _authenticate_recorded(db: Session, username: str, password: str, address: str) -> User | None:
    """authenticate(), with the login (or the failed one) in the audit trail; on the password pool's thread, so
    neither the hash nor the entry's write waits in (or holds up) the shared thread pool or the event loop."""
    user = authenticate(db, username, password)
    if user is None:
        entry = Entry("login.failed", "user", None, detail={"username": username, "address": address},
                      actor=username)  # fmt: skip
    else:
        audit_trail.set_actor(db, user)
        entry = Entry("login", "user", user.id, detail={"address": address})
    audit_trail.record(db, entry)
    db.commit()
    return user


def _record(db: Session, entry: Entry) -> None:
    audit_trail.record(db, entry)
    db.commit()


@router.post(
    "/token",
    response_model=Token,
    openapi_extra={"requestBody": _BODY},
    responses={
        401: {"description": "wrong username or password"},
        429: {"description": "too many failed logins (the account is locked, or the address blocked): Retry-After"},
    },
)
async def login(request: Request, context: ContextDep, db: DbDep) -> Token:
    """Log in: a bearer token for `Authorization: Bearer <token>`, valid CUFFGUARD_TOKEN_MINUTES (default 60).
    5 failed logins in a row lock the account for 15 min (a clinician can lift it); 20 failed logins from one
    address within a minute block it for the rest of that minute: 429 with Retry-After (seconds)."""
    creds = await _credentials(request)
    address = request.client.host if request.client else "unknown"
    limits = context.logins
    limits.begin(creds.username, address)
    try:
        user = await context.password_pool.run(_authenticate_recorded, db, creds.username, creds.password, address)
    except BaseException:
        limits.abandoned(creds.username, address)
        raise
    if user is None:
        if limits.failed(creds.username, address):
            failures = limits.limits.account_failures
            audit(context.settings.data_dir, "account locked", username=creds.username, address=address,
                  failures=failures)  # fmt: skip
            entry = Entry("login.locked", "user", None, detail={"username": creds.username, "address": address,
                          "failures": failures}, actor=SERVER)  # fmt: skip
            await context.password_pool.run(_record, db, entry)
        raise NotAuthenticated("wrong username or password")
    limits.succeeded(creds.username, address)
    stamp = password_stamp(user.password_hash)
    token, expires = create_token(user.id, user.role, stamp, context.secret, context.settings.token_minutes)
    return Token(
        access_token=token, expires_at=expires, role=user.role,  # type: ignore[arg-type]
        must_change_password=user.must_change_password,
    )  # fmt: skip


class LockoutPublic(BaseModel):
    username: str
    failures: int = Field(description="failed logins in a row that locked it")
    until: datetime = Field(description="when the lockout ends by itself (UTC)")
    retry_after_s: float = Field(description="seconds until then")


Username = Annotated[str, Path(min_length=1, max_length=1024, description="the locked account's username")]


@router.get("/lockouts", response_model=list[LockoutPublic])
def list_lockouts(_: ClinicianUser, context: ContextDep) -> list[LockoutPublic]:
    """Accounts locked now after failed logins (kept in memory: a restart of the server lifts them all)."""
    return [LockoutPublic.model_validate(lock, from_attributes=True) for lock in context.logins.lockouts()]


@router.delete(
    "/lockouts/{username}", status_code=status.HTTP_204_NO_CONTENT, responses={404: {"description": "not locked"}}
)
def lift_lockout(username: Username, user: ClinicianUser, context: ContextDep, db: DbDep) -> None:
    """Lift an account's lockout now (in the audit trail, with who lifted it)."""
    if not context.logins.lift(username):
        raise NotFound(f"the account {username!r} is not locked", field="username")
    audit(context.settings.data_dir, "lockout lifted", username=username, by=user.username)
    _record(db, Entry("login.unlocked", "user", None, detail={"username": username}))
