"""The identity fields of a patient, checked against the store before they are written: the record number unique
in the clinic (without case), the responsible clinician an active clinician account."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.errors import Conflict, InvalidInput
from app.store.tables import Patient, User


def check_identity(db: Session, fields: dict[str, Any], patient_id: int | None = None) -> None:
    """Conflict if another patient (archived ones too) has `fields`' record_number; InvalidInput naming
    responsible_clinician_id if it is not an active clinician's account. `patient_id`: the patient being changed
    (None: a new one). Only the keys present are checked."""
    number = fields.get("record_number")
    if number is not None:
        query = select(Patient).where(func.lower(Patient.record_number) == number.lower())
        if patient_id is not None:
            query = query.where(Patient.id != patient_id)
        other = db.scalar(query.limit(1))
        if other is not None:
            raise Conflict(
                f"record_number: patient {other.id} ({other.name}) has the record number {other.record_number!r}"
                f"{' (archived)' if other.archived else ''}; a record number belongs to one patient",
                field="body.record_number",
            )
    clinician_id = fields.get("responsible_clinician_id")
    if clinician_id is not None:
        user = db.get(User, clinician_id)
        if user is None or user.role != "clinician" or not user.active:
            what = (
                "no such account" if user is None
                else f"{user.username!r} is a {user.role} account" if user.role != "clinician"
                else f"{user.username!r} is deactivated"
            )  # fmt: skip
            raise InvalidInput(
                f"responsible_clinician_id: {what}; choose an active clinician (GET /api/clinicians)",
                field="body.responsible_clinician_id",
            )


def clinician_names(db: Session, ids: set[int]) -> dict[int, str]:
    """The usernames of the accounts `ids` (deactivated ones too: a patient keeps the clinician it had)."""
    if not ids:
        return {}
    rows = db.execute(select(User.id, User.username).where(User.id.in_(ids))).tuples()
    return {user_id: username for user_id, username in rows}


def active_clinicians(db: Session) -> list[User]:
    """The accounts a patient can be assigned to: active clinicians, by username."""
    query = select(User).where(User.role == "clinician", User.active.is_(True)).order_by(User.username)
    return list(db.scalars(query))
