"""The clinicians a patient can be assigned to (the responsible clinician of a profile, the list's filter)."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel

from app.api.deps import ClinicianUser, DbDep
from app.store.patient_identity import active_clinicians

router = APIRouter(prefix="/api/clinicians", tags=["patients"])


class ClinicianPublic(BaseModel):
    id: int
    username: str


@router.get("", response_model=list[ClinicianPublic])
def list_clinicians(_: ClinicianUser, db: DbDep) -> list[ClinicianPublic]:
    """The active clinician accounts, by username: the choices of a patient's responsible clinician."""
    return [ClinicianPublic(id=u.id, username=u.username) for u in active_clinicians(db)]
