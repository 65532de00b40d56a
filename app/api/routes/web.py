"""The browser side, served by the app: the dashboard at /, the patient view at /patient/{session_id}, their
files under /web/ (from Settings.web_dir), and the OpenAPI docs at /docs from a Swagger UI bundled in a
Python package (swagger-ui-bundle-v2), so they work on a clinic network with no internet access."""

from __future__ import annotations

from pathlib import Path

import swagger_ui_bundle
from fastapi import APIRouter, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.types import Receive, Scope, Send

from app.api.deps import MAX_ID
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
def docs(request: Request) -> HTMLResponse:
    return get_swagger_ui_html(
        openapi_url=request.app.openapi_url or "/openapi.json",
        title="cuffguard API",
        swagger_js_url=f"{DOCS_ASSETS}/swagger-ui-bundle.js",
        swagger_css_url=f"{DOCS_ASSETS}/swagger-ui.css",
        swagger_favicon_url=f"{DOCS_ASSETS}/favicon-32x32.png",
    )
