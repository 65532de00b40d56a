"""The browser side, served by the app: the dashboard at /, the patient view at /patient/{session_id}, their
files under /web/ (from Settings.web_dir), and the OpenAPI docs at /docs from a Swagger UI bundled in a
Python package (swagger-ui-bundle-v2), so they work on a clinic network with no internet access.

The schema, /openapi.json, is for logged-in users (a bearer token) unless Settings.public_docs
(CUFFGUARD_PUBLIC_DOCS=1) opens it; the /docs page is a shell (web/docs.html) that logs in first and sends the
token with the schema request."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import swagger_ui_bundle
from fastapi import APIRouter, Depends, Request
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.types import Receive, Scope, Send

from app.api.context import AppContext
from app.api.deps import MAX_ID, bearer_scheme, user_from_token
from app.core.errors import NotFound

router = APIRouter(include_in_schema=False)
DOCS_ASSETS = "/docs/assets"
swagger_assets = StaticFiles(directory=swagger_ui_bundle.swagger_ui_path)


class WebFiles:
    """StaticFiles over the settings' web folder, made on the first request (settings are read at start)."""

    def __init__(self) -> None:
        self._files: StaticFiles | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self._files is None:
            self._files = StaticFiles(directory=scope["app"].state.context.settings.web_dir)
        await self._files(scope, receive, send)


def _page(request: Request, name: str) -> FileResponse:
    path: Path = request.app.state.context.settings.web_dir / name
    if not path.is_file():
        raise NotFound(f"the web page {name} is not installed (CUFFGUARD_WEB: {path.parent})")
    return FileResponse(path, media_type="text/html", headers={"Cache-Control": "no-cache"})


@router.get("/")
def dashboard(request: Request) -> FileResponse:
    return _page(request, "index.html")


@router.get("/patient/{session_id}")
def patient_view(request: Request, session_id: int) -> FileResponse:
    if not 1 <= session_id <= MAX_ID:
        raise NotFound(f"no session {session_id}", field="session_id")
    return _page(request, "patient.html")


@router.get("/docs")
def docs(request: Request) -> FileResponse:
    return _page(request, "docs.html")


@router.get("/openapi.json")
def openapi(request: Request, token: Annotated[str | None, Depends(bearer_scheme)]) -> JSONResponse:
    """The OpenAPI schema: 401 without a valid token, unless Settings.public_docs."""
    context: AppContext = request.app.state.context
    if not context.settings.public_docs:
        with context.sessions() as db:
            user_from_token(context, db, token)
    schema: dict[str, Any] = request.app.openapi()
    return JSONResponse(schema)
