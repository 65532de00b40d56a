"""Valid JSON that is not sense, refused at the edge: NaN, Infinity or a lone surrogate anywhere in a JSON body.

Python's json module reads `NaN`, `Infinity`, `-Infinity` (and 1e999 as infinity) and `"\\ud800"` (a lone UTF-16
surrogate, which no UTF-8 text can hold): a field without its own finiteness check took them, and a 422 that
echoed them could not be written (a 500 and a reset connection). JsonGuard, an ASGI middleware, reads a JSON
request's body once, and answers 422 in the API's validation shape naming the first such value's field
(`{"detail": [{"loc": ["body", "upper_arm_length_m"], "msg": ..., "type": "finite_number"}]}`) before any route
sees it; the value itself is never echoed. Other bodies pass on untouched (the route reads them as sent).

`validation_error_handler` replaces FastAPI's own for RequestValidationError: the same shape, but an input is
echoed only when it is short, serialisable JSON and not a secret (a field named like a password, secret or
token), so that no 422 can fail to serialise or show a password.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from app.core.errors import plain_message

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

_SURROGATE = re.compile("[\ud800-\udfff]")
SECRET_FIELDS = ("password", "secret", "token")  # a field whose name contains one of these is never echoed
MAX_ECHO_CHARS = 200  # longer inputs are not echoed in a 422


class _Constant:
    def __init__(self, name: str) -> None:
        self.name = name


def find_nonsense(value: Any, loc: list[str | int]) -> tuple[list[str | int], str, str] | None:
    """(loc, type, message) of the first non-finite number or lone surrogate in a parsed JSON value."""
    stack: list[tuple[Any, list[str | int]]] = [(value, loc)]
    while stack:
        item, where = stack.pop()
        if isinstance(item, _Constant) or (isinstance(item, float) and not math.isfinite(item)):
            shown = item.name if isinstance(item, _Constant) else "a number too large"
            return where, "finite_number", f"must be a finite number, not {shown} (NaN and Infinity are not numbers)"
        if isinstance(item, str) and _SURROGATE.search(item):
            return where, "string_unicode", "must be valid Unicode text (a lone surrogate is not a character)"
        if isinstance(item, dict):
            for key, child in reversed(list(item.items())):
                if _SURROGATE.search(key):
                    return [*where, "(a key)"], "string_unicode", "a field name must be valid Unicode text"
                stack.append((child, [*where, key]))
        elif isinstance(item, list):
            stack.extend((child, [*where, k]) for k, child in reversed(list(enumerate(item))))
    return None


def _is_json(scope: Scope) -> bool:
    for name, value in scope.get("headers", ()):
        if name == b"content-type":
            media = value.split(b";", 1)[0].strip().lower()
            return media == b"application/json" or media.endswith(b"+json")
    return False


class JsonGuard:
    """ASGI middleware: a JSON body with NaN, Infinity or a lone surrogate gets a 422 naming the field."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not _is_json(scope):
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        problem = None
        if body:
            try:
                parsed = json.loads(body, parse_constant=_Constant)
            except (ValueError, RecursionError):
                parsed = None  # not JSON: the route's own validation says so
            problem = find_nonsense(parsed, ["body"]) if parsed is not None else None
        if problem is not None:
            loc, kind, msg = problem
            response = JSONResponse({"detail": [{"loc": loc, "msg": msg, "type": kind}]}, status_code=422)
            await response(scope, receive, send)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


def _secret(loc: list[Any]) -> bool:
    return any(isinstance(part, str) and any(s in part.lower() for s in SECRET_FIELDS) for part in loc)


def _echo(value: Any) -> bool:
    try:
        text = json.dumps(value, allow_nan=False, ensure_ascii=False)
        text.encode("utf-8")
    except (TypeError, ValueError, UnicodeEncodeError, RecursionError):
        return False
    return len(text) <= MAX_ECHO_CHARS


async def validation_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """FastAPI's 422 shape (loc, msg, type; input only when short, serialisable and not a secret)."""
    assert isinstance(exc, RequestValidationError)
    detail = []
    for error in exc.errors():
        loc = [part if isinstance(part, (str, int)) else str(part) for part in error.get("loc", ())]
        msg = plain_message(str(error.get("msg", "invalid")))
        item: dict[str, Any] = {"loc": loc, "msg": msg if _echo(msg) else "invalid", "type": error.get("type", "")}
        if "input" in error and not _secret(loc) and _echo(error["input"]):
            item["input"] = error["input"]
        detail.append(item)
    return JSONResponse({"detail": detail}, status_code=422)
