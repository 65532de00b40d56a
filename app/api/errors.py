"""Domain errors (app.core.errors) translated to HTTP responses, here and only here.

A 422 from the service has FastAPI's validation shape, {"detail": [{"loc": [...], "msg": ..., "type": ...}]},
so clients read every 422 the same way, with the field named in loc and in msg. A JSON body with NaN, Infinity
or a lone surrogate gets one too, naming the field, before any route sees it, and no 422 echoes a password or
fails to serialise what it echoes (app.api.json_guard).
"""

from __future__ import annotations

import math

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from app.api.json_guard import JsonGuard, validation_error_handler
from app.core import errors

STATUS = {
    errors.NotFound: 404,
    errors.Conflict: 409,
    errors.InvalidInput: 422,
    errors.TooLarge: 413,
    errors.NotAuthenticated: 401,
    errors.Forbidden: 403,
    errors.TooManyRequests: 429,
}


def service_status(exc: errors.ServiceError) -> int:
    """The HTTP status of a domain error (also the answer to a refused WebSocket upgrade)."""
    for cls in type(exc).__mro__:
        if cls in STATUS:
            return STATUS[cls]
    return 400


async def service_error_handler(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, errors.ServiceError)
    status = service_status(exc)
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    if isinstance(exc, errors.TooManyRequests):
        headers = {"Retry-After": str(max(1, math.ceil(exc.retry_after_s)))}
    if status == 422:
        loc = exc.field.split(".") if exc.field else ["body"]
        detail: object = [{"loc": loc, "msg": exc.message, "type": "value_error"}]
    else:
        detail = exc.message
    return JSONResponse({"detail": detail}, status_code=status, headers=headers)


def install(app: FastAPI) -> None:
    app.add_exception_handler(errors.ServiceError, service_error_handler)
    app.add_exception_handler(RequestValidationError, validation_error_handler)
    app.add_middleware(JsonGuard)
