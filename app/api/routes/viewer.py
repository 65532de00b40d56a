"""GET /api/viewer: whether the 3D strain-sphere view (viser) runs, and what it shows (to those who may see it).

The view itself is served at /api/sessions/{id}/viewer/ (app/api/routes/viewer_proxy.py); viser's own port is
bound to 127.0.0.1 only."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel, Field

from app.api.deps import CurrentUser, DbDep
from app.api.routes.sessions import readable
from app.core.errors import ServiceError

router = APIRouter(prefix="/api/viewer", tags=["viewer"])


class ViewerStatus(BaseModel):
    available: bool = Field(description="false: the server runs without the 3D view (--viewer-port off, or taken)")
    port: int | None = Field(
        description="its TCP port on 127.0.0.1 (loopback only: browsers open /api/sessions/{id}/viewer/)"
    )
    session_id: int | None = Field(
        description="the session it shows (the last one with telemetry), if the caller may read it; else null"
    )
    updates: int = Field(description="scene updates so far")
    clients: int = Field(description="browsers connected to it")
    error: str = Field(description="why the last update failed, or empty")


@router.get("", response_model=ViewerStatus)
def viewer_status(request: Request, user: CurrentUser, db: DbDep) -> ViewerStatus:
    viewer = getattr(request.app.state, "viewer", None)
    if viewer is None:
        return ViewerStatus(available=False, port=None, session_id=None, updates=0, clients=0, error="")
    status = viewer.status()
    if status["session_id"] is not None:
        try:
            readable(db, status["session_id"], user)
        except ServiceError:  # a patient account sees its own sessions only
            status = {**status, "session_id": None}
    return ViewerStatus(available=True, **status)
