"""POST /api/auth/token: username and password (form, as OAuth2 clients send them, or JSON) -> bearer token."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from app.api.deps import ContextDep, DbDep
from app.core.errors import NotAuthenticated
from app.core.security import create_token, password_stamp
from app.models.users import LoginRequest, Token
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


@router.post(
    "/token",
    response_model=Token,
    openapi_extra={"requestBody": _BODY},
    responses={401: {"description": "wrong username or password"}},
)
async def login(request: Request, context: ContextDep, db: DbDep) -> Token:
    """Log in: a bearer token for `Authorization: Bearer <token>`, valid CUFFGUARD_TOKEN_MINUTES (default 60)."""
    creds = await _credentials(request)
    user = await run_in_threadpool(authenticate, db, creds.username, creds.password)
    if user is None:
        raise NotAuthenticated("wrong username or password")
    stamp = password_stamp(user.password_hash)
    token, expires = create_token(user.id, user.role, stamp, context.secret, context.settings.token_minutes)
    return Token(
        access_token=token, expires_at=expires, role=user.role,  # type: ignore[arg-type]
        must_change_password=user.must_change_password,
    )  # fmt: skip
