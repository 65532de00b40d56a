"""Security headers on every HTTP response: SecurityHeaders, a pure ASGI middleware (the app's outermost).

- Content-Security-Policy: the pages load scripts, styles, images and connections from the server itself only;
  no inline script anywhere (the pages and the API docs, web/docs.js, are modules and files); they may be framed
  by the server's own pages only (the patient view frames the 3D view), and frame nothing but the server's pages.
  The 3D view (viser's client, through /api/sessions/{id}/viewer/) is a built React and WebAssembly app that sets
  inline styles, starts workers from blobs, evaluates strings as script and loads itself from one inline script
  (which adds the others): its pages get VIEWER_CSP, which allows that and still nothing from elsewhere; its
  page's inline script is allowed by its hash only, and what it loads by 'strict-dynamic' (viewer_page_csp,
  computed by the proxy from the page it serves).
- X-Content-Type-Options: nosniff (a download is never run as a script or page).
- X-Frame-Options: SAMEORIGIN (frame-ancestors for browsers without CSP).
- Referrer-Policy: no-referrer (a URL with ?token= never leaves in a Referer header).
- Cross-Origin-Opener-Policy: same-origin.
HTTPS (and with it Strict-Transport-Security) is the reverse proxy's: docs/security.md, docker/Caddyfile.
"""

from __future__ import annotations

import base64
import hashlib
import re

from app.api.json_guard import ASGIApp, Message, Receive, Scope, Send

PAGE_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; font-src 'self';"
    " connect-src 'self'; frame-src 'self'; worker-src 'self'; object-src 'none'; base-uri 'none';"
    " form-action 'self'; frame-ancestors 'self'"
)
VIEWER_CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-eval' 'wasm-unsafe-eval'; style-src 'self' 'unsafe-inline';"
    " img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self' data: blob:;"
    " worker-src 'self' blob:; object-src 'none'; base-uri 'self'; form-action 'none'; frame-ancestors 'self'"
)
_VIEWER_PATH = re.compile(r"^/api/sessions/[^/]+/viewer(/|$)")
COMMON = (
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"SAMEORIGIN"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
)


_INLINE_SCRIPT = re.compile(rb"<script(?![^>]*\bsrc=)[^>]*>(.*?)</script>", re.DOTALL | re.IGNORECASE)


def viewer_page_csp(page: bytes) -> str:
    """VIEWER_CSP with the page's own inline scripts allowed by their SHA-256 (and no other inline script)."""
    hashes = [base64.b64encode(hashlib.sha256(body).digest()).decode() for body in _INLINE_SCRIPT.findall(page)]
    allowed = "".join(f" 'sha256-{h}'" for h in hashes)
    return VIEWER_CSP.replace("script-src 'self'", f"script-src 'self'{allowed} 'strict-dynamic'", 1)


def csp_for(path: str) -> str:
    """The Content-Security-Policy of a response to `path`."""
    return VIEWER_CSP if _VIEWER_PATH.match(path) else PAGE_CSP


class SecurityHeaders:
    """ASGI middleware: the headers above on every HTTP response, and on the HTTP answer that refuses a WebSocket
    upgrade (app.api.socket_relay.deny); those the app set itself are kept."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        extra = [*COMMON, (b"content-security-policy", csp_for(scope["path"]).encode())]

        async def with_headers(message: Message) -> None:
            if message["type"] in ("http.response.start", "websocket.http.response.start"):
                headers = list(message.get("headers", []))
                present = {bytes(name).lower() for name, _ in headers}
                headers += [(name, value) for name, value in extra if name not in present]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, with_headers)
