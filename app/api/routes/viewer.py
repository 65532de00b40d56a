"""GET /api/viewer: where the 3D strain-sphere view (viser) is, and what it shows."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field

from app.api.deps import CurrentUser

router = APIRouter(prefix="/api/viewer", tags=["viewer"])


class ViewerStatus(BaseModel):
    available: bool = Field(description="false: the server runs without the 3D view (--viewer-port off, or taken)")
    port: int | None = Field(description="its TCP port on the server's host (open http://HOST:PORT/)")
    session_id: int | None = Field(description="the session it shows (the last one with telemetry)")
    updates: int = Field(description="scene updates so far")
    clients: int = Field(description="browsers connected to it")
    error: str = Field(description="why the last update failed, or empty")


@router.get("", response_model=ViewerStatus)
def viewer_status(request: Request, _: CurrentUser) -> ViewerStatus:
    viewer = getattr(request.app.state, "viewer", None)
    if viewer is None:
        return ViewerStatus(available=False, port=None, session_id=None, updates=0, clients=0, error="")
    return ViewerStatus(available=True, **viewer.status())
