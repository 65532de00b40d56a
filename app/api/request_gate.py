"""Authentication and a body limit before any request body is read: RequestGate, a pure ASGI middleware.

FastAPI reads (and spools) a request's body before it solves the route's dependencies, so a route's own token
check came only after the whole body: a 1.5 GB upload with no token was spooled to disk before its 401. The
gate is the app's outermost middleware and decides, from the headers alone, per route:
- a route that needs a login (its OpenAPI operation declares the bearer scheme: its dependencies include
  CurrentUser, as every role check does) gets 401 at once when the request has no bearer token, or one whose
  signature or expiry is wrong (the route then checks the account itself, as before);
- a body larger than the route's limit gets 413 at once when its Content-Length says so, and as soon as the
  bytes received pass the limit otherwise (a chunked body, or one longer than declared);
- the limit is JSON_BODY_BYTES for every route, except those that take a multipart/form-data body (a
  strain-map upload): Settings.max_upload_bytes plus MULTIPART_OVERHEAD_BYTES for the form's framing.
The rules come from the app's own OpenAPI schema, so what the schema documents is what the gate enforces.
Those answers carry `Connection: close`, and the body is never read: the server closes the connection rather
than draining it. A client that sends `Expect: 100-continue` never sends the body at all.
WebSocket connections pass untouched (their routes authenticate before accepting).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from starlette.responses import JSONResponse
from starlette.routing import compile_path

from app.api.deps import TOKEN_REQUIRED
from app.api.json_guard import ASGIApp, Message, Receive, Scope, Send
from app.core.errors import NotAuthenticated
from app.core.security import decode_token

JSON_BODY_BYTES = 1 << 20  # 1 MiB: every JSON or form body of the API (the largest real one is a few kB)
MULTIPART_OVERHEAD_BYTES = 64 << 10  # a multipart form's boundaries and part headers around an uploaded file


@dataclass(frozen=True)
class RoutePolicy:
    needs_login: bool  # the operation declares the bearer scheme (its dependencies include CurrentUser)
    upload: bool  # the operation takes a multipart/form-data body (a file)


_OPEN = RoutePolicy(needs_login=False, upload=False)  # no route, a page, a static file, the login itself


def route_policies(schema: dict[str, Any]) -> list[tuple[re.Pattern[str], str, RoutePolicy]]:
    """(path pattern, method, policy) of every operation of an OpenAPI schema: the rules the schema documents
    (its `security` and its request body's media types) are the ones the gate enforces."""
    table = []
    for path, operations in schema.get("paths", {}).items():
        pattern = compile_path(path)[0]
        for method, operation in operations.items():
            content = operation.get("requestBody", {}).get("content", {})
            policy = RoutePolicy(needs_login=bool(operation.get("security")), upload="multipart/form-data" in content)
            table.append((pattern, method.upper(), policy))
    return table


class BodyTooLarge(Exception):
    """The body passed the route's limit while it was being received (the gate has answered 413)."""


def _header(scope: Scope, name: bytes) -> bytes | None:
    for key, value in scope.get("headers", ()):
        if key == name:
            return bytes(value)
    return None


def bearer_token(scope: Scope) -> str | None:
    """The token of an `Authorization: Bearer <token>` header (the scheme in any case), or None."""
    value = _header(scope, b"authorization")
    if value is None:
        return None
    scheme, _, token = value.decode("latin-1").partition(" ")
    return token.strip() or None if scheme.lower() == "bearer" else None


class RequestGate:
    """ASGI middleware: 401 and 413 from the headers, before the body is read (see the module docstring)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app
        self._table: list[tuple[re.Pattern[str], str, RoutePolicy]] | None = None

    def policy(self, scope: Scope) -> RoutePolicy:
        if self._table is None:
            self._table = route_policies(scope["app"].openapi())
        partial: RoutePolicy | None = None
        for pattern, method, policy in self._table:
            if pattern.match(scope["path"]):
                if method == scope["method"]:
                    return policy
                partial = partial or policy  # the path matches, the method not (405): the same rules
        return partial or _OPEN

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        context = scope["app"].state.context
        policy = self.policy(scope)
        if policy.needs_login:
            problem = self._login_problem(scope, context.secret)
            if problem is not None:
                await _refuse(scope, send, 401, problem, [(b"www-authenticate", b"Bearer")])
                return
        limit = context.settings.max_upload_bytes + MULTIPART_OVERHEAD_BYTES if policy.upload else JSON_BODY_BYTES
        declared = _header(scope, b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            await _refuse(scope, send, 413, _too_large(limit))
            return
        await self._limited(scope, receive, send, limit)

    @staticmethod
    def _login_problem(scope: Scope, secret: str) -> str | None:
        token = bearer_token(scope)
        if token is None:
            return TOKEN_REQUIRED
        try:
            decode_token(token, secret)
        except NotAuthenticated as exc:
            return exc.message
        return None

    async def _limited(self, scope: Scope, receive: Receive, send: Send, limit: int) -> None:
        received = 0
        refused = False
        started = False

        async def counted() -> Message:
            nonlocal received, refused
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    refused = True
                    if not started:
                        await _refuse(scope, send, 413, _too_large(limit))
                    raise BodyTooLarge(_too_large(limit))
            return message

        async def tracked(message: Message) -> None:
            nonlocal started
            if refused:
                return  # the gate has answered 413; whatever the app makes of the cut body is not sent
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counted, tracked)
        except Exception:
            if not refused:
                raise
            # the app's error (or the reader's) from the body cut at the limit: answered 413 already


def _too_large(limit: int) -> str:
    return f"the request body is larger than {limit} bytes, the limit of this route"


async def _refuse(
    scope: Scope, send: Send, status: int, detail: str, headers: list[tuple[bytes, bytes]] | None = None
) -> None:
    """Answer with the API's error shape and close the connection (the body is never read)."""
    response = JSONResponse({"detail": detail}, status_code=status)
    response.raw_headers.extend([*(headers or []), (b"connection", b"close")])

    async def no_body() -> Message:
        return {"type": "http.disconnect"}

    await response(scope, no_body, send)
