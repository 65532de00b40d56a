"""Reports: one session, or a patient's course of sessions, as a printable HTML page (default) or a PDF
(`?format=pdf`), signed with the account that asked for it (app.reports)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, Response
from fastapi.concurrency import run_in_threadpool

from app.api.deps import ContextDep, CurrentUser, DbDep, PatientId, PatientReader, SessionId
from app.api.routes.sessions import readable
from app.reports.content import (
    Chart,
    ReportContent,
    figure_rows,
    patient_rows,
    progress_table,
    session_chart,
    session_rows,
)
from app.sessions.outcome import log_summary
from app.store import patients, progress, sessions

router = APIRouter(tags=["reports"])
Format = Annotated[Literal["html", "pdf"], Query(description="html (printable page) or pdf")]
RESPONSES: dict[int | str, dict[str, Any]] = {200: {"content": {"text/html": {}, "application/pdf": {}}}}


def _respond(report: ReportContent, fmt: str, name: str, server_url: str) -> Response:
    if fmt == "pdf":
        from app.reports.pdf import render_pdf  # ReportLab: loaded on the first PDF

        headers = {"Content-Disposition": f'attachment; filename="{name}.pdf"'}
        return Response(render_pdf(report), media_type="application/pdf", headers=headers)
    from app.reports.html import render_html

    return Response(render_html(report, server_url), media_type="text/html; charset=utf-8")


@router.get("/api/sessions/{session_id}/report", response_class=Response, responses=RESPONSES)
async def session_report(
    session_id: SessionId, user: CurrentUser, context: ContextDep, db: DbDep, request: Request, format: Format = "html"
) -> Response:
    """The session's report: the patient, the plan (mode, threshold, stiffness, robot), its figures (time guided
    by zones and at range limits, peak strain per tendon, range covered, torques, safe-state entries) and the
    session's chart; signed with the caller's account and a SHA-256 digest of its content."""
    row = readable(db, session_id, user)
    patient = patients.get_patient(db, row.patient_id)
    log = sessions.log_path(context.settings.data_dir, row.id)
    summary = row.summary or (log_summary(log, row.id) if log.is_file() else None)

    def build() -> ReportContent:
        zone = context.settings.timezone
        report = ReportContent(title=f"cuffguard session report: session {row.id}, {patient.name}", zone=zone)
        report.sections = [("Patient", patient_rows(patient)), ("Plan", session_rows(row, zone)),
                           ("Figures", figure_rows(summary))]  # fmt: skip
        chart = session_chart(log, context.settings.tmp_dir)
        report.charts = [chart] if chart else []
        return report.sign(user)

    report = await run_in_threadpool(build)
    name = f"cuffguard-session-{row.id}-report"
    return await run_in_threadpool(_respond, report, format, name, str(request.base_url))


@router.get("/api/patients/{patient_id}/report", response_class=Response, responses=RESPONSES)
async def course_report(
    patient_id: PatientId,
    user: PatientReader,
    context: ContextDep,
    db: DbDep,
    request: Request,
    format: Format = "html",
) -> Response:
    """The course of sessions: the patient, one row per ended session, and the progress chart; signed as above."""
    from app.progress_figure import progress_png

    patient = patients.get_patient(db, patient_id)
    entries = progress.progress(db, patient_id)

    def build() -> ReportContent:
        title = f"cuffguard course report: {patient.name}, {len(entries)} sessions"
        report = ReportContent(title=title, zone=context.settings.timezone)
        report.sections = [("Patient", patient_rows(patient))]
        header, rows = progress_table(entries, context.settings.timezone)
        report.tables = [("Sessions", header, rows)]
        if entries:
            report.charts = [Chart("Session by session: range covered, time guided, peak strain per tendon "
                                   "against the threshold, guidance events.",
                                   progress_png(entries, f"{patient.name}: progress",
                                                context.settings.timezone))]  # fmt: skip
        return report.sign(user)

    report = await run_in_threadpool(build)
    name = f"cuffguard-patient-{patient_id}-report"
    return await run_in_threadpool(_respond, report, format, name, str(request.base_url))
