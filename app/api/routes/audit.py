"""GET /api/audit: the audit trail (clinicians with the admin right), newest first, filtered by patient, account,
action and time; as JSON or, with ?format=csv, a CSV file for the clinic (times in UTC and in the clinic's
time zone)."""

from __future__ import annotations

import csv
import io
import json
from datetime import datetime
from typing import Annotated, Literal
from zoneinfo import ZoneInfo

from fastapi import APIRouter, Query
from fastapi.responses import Response
from pydantic import AwareDatetime

from app.api.deps import AdminUser, ContextDep, DbDep
from app.core.errors import InvalidInput
from app.models.audit import AuditEntryPublic, AuditTarget
from app.models.ids import ID_TEXT, MAX_ID
from app.store import audit_trail
from app.store.tables import AuditEntry

router = APIRouter(prefix="/api/audit", tags=["audit"])

MAX_ENTRIES = 5000
CSV_COLUMNS = ("id", "when_utc", "when_clinic", "who", "action", "target_type", "target_id", "patient_id", "old",
               "new", "detail")  # fmt: skip


def to_public(e: AuditEntry) -> AuditEntryPublic:
    return AuditEntryPublic(
        id=e.id, when=e.at, who=e.actor, who_id=e.actor_id, action=e.action,
        target=AuditTarget(type=e.target_type, id=e.target_id), patient_id=e.patient_id, old=e.old, new=e.new,
        detail=e.detail,
    )  # fmt: skip


def _csv(rows: list[AuditEntry], zone: ZoneInfo) -> str:
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(CSV_COLUMNS)
    for e in rows:
        values = [json.dumps(v, ensure_ascii=False) if v is not None else "" for v in (e.old, e.new, e.detail)]
        writer.writerow([e.id, e.at.isoformat(), e.at.astimezone(zone).isoformat(), e.actor, e.action,
                         e.target_type, e.target_id if e.target_id is not None else "",
                         e.patient_id if e.patient_id is not None else "", *values])  # fmt: skip
    return out.getvalue()


@router.get(
    "",
    response_model=list[AuditEntryPublic],
    responses={200: {"content": {"text/csv": {}}, "description": "the entries (JSON, or CSV with format=csv)"}},
)
def read_audit(
    _: AdminUser,
    context: ContextDep,
    db: DbDep,
    patient_id: Annotated[int | None, ID_TEXT, Query(ge=1, le=MAX_ID, description="only this patient's")] = None,
    user: Annotated[str | None, Query(min_length=1, max_length=64, description="only this account's")] = None,
    action: Annotated[
        str | None, Query(min_length=1, max_length=64, description="an action, or a family: session, user, ...")
    ] = None,
    since: Annotated[AwareDatetime | None, Query(description="from this time on (with its zone)")] = None,
    until: Annotated[AwareDatetime | None, Query(description="before this time (with its zone)")] = None,
    limit: Annotated[int, Query(ge=1, le=MAX_ENTRIES, description="at most this many, newest first")] = 500,
    format: Annotated[Literal["json", "csv"], Query(description="csv: a file to download")] = "json",
) -> list[AuditEntryPublic] | Response:
    """Every change that matters, newest first: profile and range edits, thresholds, map imports and deletions,
    session commands (start, pause, resume, stop, a new threshold) and ends, logins (and failed ones), account
    changes. Times are UTC; the CSV adds them in the clinic's time zone (CUFFGUARD_TIMEZONE)."""
    if since is not None and until is not None and until <= since:
        raise InvalidInput("until: must be after since", field="query.until")
    rows = audit_trail.entries(db, patient_id, user, action, since, until, limit)
    if format == "csv":
        zone = ZoneInfo(context.settings.timezone)
        stamp = datetime.now(zone).strftime("%Y%m%d-%H%M")
        return Response(
            _csv(rows, zone), media_type="text/csv; charset=utf-8",
            headers={"Content-Disposition": f'attachment; filename="cuffguard-audit-{stamp}.csv"'},
        )  # fmt: skip
    return [to_public(e) for e in rows]
