"""A patient's progress across sessions: figures per ended session (JSON, CSV for spreadsheets) and a chart."""

from __future__ import annotations

from fastapi import APIRouter, Response
from fastapi.concurrency import run_in_threadpool

from app.api.deps import ContextDep, DbDep, PatientId, PatientReader
from app.models.progress import ProgressEntry
from app.store import patients, progress

router = APIRouter(prefix="/api/patients/{patient_id}", tags=["progress"])


@router.get("/progress", response_model=list[ProgressEntry])
def read_progress(patient_id: PatientId, _: PatientReader, db: DbDep) -> list[ProgressEntry]:
    """One entry per ended session, oldest first: its date, the range covered per angle, the time guided by
    strain zones and at range limits, the peak strain per tendon, the guidance events."""
    patients.get_patient(db, patient_id)  # 404 for an unknown patient
    return progress.progress(db, patient_id)


@router.get("/progress.csv", response_class=Response, responses={200: {"content": {"text/csv": {}}}})
def progress_csv(patient_id: PatientId, _: PatientReader, db: DbDep) -> Response:
    """The same entries as CSV (one row per session), to open in a spreadsheet."""
    patients.get_patient(db, patient_id)
    body = progress.progress_csv(progress.progress(db, patient_id))
    disposition = f'attachment; filename="cuffguard-patient-{patient_id}-progress.csv"'
    return Response(body, media_type="text/csv; charset=utf-8", headers={"Content-Disposition": disposition})


@router.get("/progress.png", response_class=Response, responses={200: {"content": {"image/png": {}}}})
async def progress_png(patient_id: PatientId, _: PatientReader, db: DbDep, context: ContextDep) -> Response:
    """The progress chart: range covered, time guided, peak strain per tendon against the threshold, guidance
    events, session by session."""
    from app.progress_figure import progress_png as draw  # matplotlib: loaded on the first chart

    patient = patients.get_patient(db, patient_id)
    entries = progress.progress(db, patient_id)
    title = f"{patient.name} (patient {patient.id}): progress"
    png = await run_in_threadpool(draw, entries, title, context.settings.timezone)  # dates in the clinic's zone
    return Response(png, media_type="image/png")
