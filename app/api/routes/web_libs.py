"""The browser libraries the pages use, installed from the npm registry at setup (scripts/web_libs.sh, into
app.core.paths.web_libs_dir(), never copied into the repository), served under /web-libs/{library}/: only each
library's built files (its dist/ folder). A library that is not installed answers 404 with the step that
installs it; the page that uses it says what is missing and goes on without it.
"""

from __future__ import annotations

from pathlib import Path

from fastapi.staticfiles import StaticFiles
from starlette.responses import JSONResponse
from starlette.types import Receive, Scope, Send

from app.core.paths import web_libs_dir

PREFIX = "/web-libs"
LIBRARIES = {"uplot": Path("node_modules") / "uplot" / "dist"}  # URL name -> folder under web_libs_dir()


class LibraryFiles:
    """StaticFiles over one installed library's folder, found on the first request (installed after the start:
    found then)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._files: StaticFiles | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self._files is None:
            folder = web_libs_dir() / LIBRARIES[self.name]
            if not folder.is_dir():
                message = f"the browser library {self.name} is not installed ({folder}): run scripts/setup.sh"
                await JSONResponse({"detail": message}, status_code=404)(scope, receive, send)
                return
            self._files = StaticFiles(directory=folder)
        await self._files(scope, receive, send)


def mounts() -> list[tuple[str, LibraryFiles]]:
    """(path, app) of each library, for app.mount."""
    return [(f"{PREFIX}/{name}", LibraryFiles(name)) for name in LIBRARIES]
