"""Strain-map generation jobs: start one for a patient, list them, poll one or follow it live, cancel it."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Path, WebSocket, WebSocketDisconnect, status
from fastapi.concurrency import run_in_threadpool

from app.api.context import AppContext
from app.api.deps import (
    MAX_ID,
    ClinicianUser,
    ContextDep,
    CurrentUser,
    DbDep,
    PatientId,
    PatientReader,
    user_from_token,
)
from app.core.errors import Forbidden, ServiceError
from app.models.ids import ID_TEXT
from app.models.jobs import JobPublic, MapGenerationRequest
from app.store import jobs

router = APIRouter(tags=["jobs"])
JobId = Annotated[int, ID_TEXT, Path(ge=1, le=MAX_ID, description="job id")]


@router.post("/api/patients/{patient_id}/maps/generate", response_model=JobPublic, status_code=status.HTTP_202_ACCEPTED)
def generate_maps(
    patient_id: PatientId, data: MapGenerationRequest, user: ClinicianUser, context: ContextDep, db: DbDep
) -> JobPublic:
    """Queue a strain-map generation (cuffguard's built-in OpenSim shoulder model, scaled to the patient). Poll
    GET /api/jobs/{id} for progress; when it succeeds, `result_map_id` is the new map set of the patient."""
    job = jobs.create_generation_job(db, patient_id, data, user.username)
    context.jobs.wake()
    return jobs.to_public(job)


@router.get("/api/patients/{patient_id}/jobs", response_model=list[JobPublic])
def list_jobs(patient_id: PatientId, _: PatientReader, db: DbDep) -> list[JobPublic]:
    return [jobs.to_public(j) for j in jobs.list_jobs(db, patient_id)]


@router.get("/api/jobs/{job_id}", response_model=JobPublic)
def read_job(job_id: JobId, user: CurrentUser, db: DbDep) -> JobPublic:
    job = jobs.get_job(db, job_id)
    if user.role == "patient" and user.patient_id != job.patient_id:
        raise Forbidden("a patient account may read only its own jobs")
    return jobs.to_public(job)


@router.post("/api/jobs/{job_id}/cancel", response_model=JobPublic)
def cancel_job(job_id: JobId, _: ClinicianUser, context: ContextDep, db: DbDep) -> JobPublic:
    """Cancel a queued or running job (409 if it has finished); a running one stops within a fraction of a second."""
    job = jobs.cancel_job(db, job_id)
    context.jobs.wake()
    return jobs.to_public(job)


LIVE_POLL_S = 0.2


def _job_state(context: AppContext, token: str | None, job_id: int) -> JobPublic:
    with context.sessions() as db:
        user = user_from_token(context, db, token)
        job = jobs.get_job(db, job_id)
        if user.role == "patient" and user.patient_id != job.patient_id:
            raise Forbidden("a patient account may read only its own jobs")
        return jobs.to_public(job)


@router.websocket("/api/jobs/{job_id}/live")
async def job_live(websocket: WebSocket, job_id: int) -> None:
    """The job's state (JobPublic as JSON) on every change, every 0.2 s at most; closed (1000) when it finishes.
    Browsers cannot set headers on a WebSocket, so the bearer token may come as ?token=. Refused (1008) without
    a valid token, for a job the caller may not read, or one that does not exist."""
    context: AppContext = websocket.app.state.context
    header = websocket.headers.get("authorization", "")
    token = header.removeprefix("Bearer ").strip() or websocket.query_params.get("token")
    try:
        state = await run_in_threadpool(_job_state, context, token, job_id)
    except ServiceError as exc:
        await websocket.close(code=1008, reason=exc.message[:120])
        return
    await websocket.accept()
    last = None
    try:
        while True:
            if state != last:
                await websocket.send_text(state.model_dump_json())
                last = state
            if state.status in jobs.FINISHED:
                break
            await asyncio.sleep(LIVE_POLL_S)
            state = await run_in_threadpool(_job_state, context, token, job_id)
        await websocket.close(code=1000)
    except (WebSocketDisconnect, ServiceError):
        return
