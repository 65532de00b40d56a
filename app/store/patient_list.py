"""The patient list: which patients (archived or not, one responsible clinician's, a search) in which order, with
each one's latest session start.

Archived and clinician filters are SQL; the search and the order are Python's over the rows left (casefolded,
so "özdemir" finds "Özdemir" and sorts with it, which SQLite's ASCII-only lower() would not): a clinic's list
is hundreds or a few thousand rows.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import NamedTuple

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.models.patient_identity import PatientListQuery
from app.store.tables import Patient, SessionRecord


class ListedPatient(NamedTuple):
    patient: Patient
    last_session_at: datetime | None  # UTC: the latest session's start (None: no session has started)


def last_session_starts(db: Session, patient_ids: list[int] | None = None) -> dict[int, datetime]:
    """patient id -> when its latest session started (UTC); patients without a started session are absent."""
    query = select(SessionRecord.patient_id, func.max(SessionRecord.started_at)).group_by(SessionRecord.patient_id)
    if patient_ids is not None:
        query = query.where(SessionRecord.patient_id.in_(patient_ids))
    rows = db.execute(query.where(SessionRecord.started_at.is_not(None))).tuples()
    return {pid: _as_utc(at) for pid, at in rows if at is not None}


def _as_utc(value: datetime | str) -> datetime:
    """An aggregate's value as an aware UTC datetime (the column stores naive UTC; the text form if the driver
    hands that back)."""
    at = datetime.fromisoformat(value) if isinstance(value, str) else value
    return at if at.tzinfo is not None else at.replace(tzinfo=UTC)


def list_patients(db: Session, query: PatientListQuery, only_id: int | None = None) -> list[ListedPatient]:
    """The patients `query` selects, in its order; `only_id`: that patient alone (a patient account's own)."""
    stmt = select(Patient)
    if query.archived == "exclude":
        stmt = stmt.where(Patient.archived.is_(False))
    elif query.archived == "only":
        stmt = stmt.where(Patient.archived.is_(True))
    if query.clinician_id is not None:
        stmt = stmt.where(Patient.responsible_clinician_id == query.clinician_id)
    if only_id is not None:
        stmt = stmt.where(Patient.id == only_id)
    rows = list(db.scalars(stmt.order_by(Patient.id)))
    needle = query.search.strip().casefold()
    if needle:
        rows = [p for p in rows if needle in p.name.casefold() or needle in (p.record_number or "").casefold()]
    last = last_session_starts(db, [p.id for p in rows])
    listed = [ListedPatient(p, last.get(p.id)) for p in rows]
    return _sorted(listed, query.sort)


def _sorted(listed: list[ListedPatient], sort: str) -> list[ListedPatient]:
    """By `sort` ("-": descending), ties and missing values (last, either way) by id."""
    key_name = sort.removeprefix("-")
    if key_name == "id":
        return listed
    value = {
        "name": lambda e: e.patient.name.casefold(),
        "surgery_date": lambda e: e.patient.surgery_date,
        "last_session": lambda e: e.last_session_at,
    }[key_name]
    present = [e for e in listed if value(e) is not None]
    missing = [e for e in listed if value(e) is None]
    present.sort(key=lambda e: e.patient.id)
    present.sort(key=value, reverse=sort.startswith("-"))  # stable: equal values stay by id
    return present + missing
