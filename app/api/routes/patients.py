"""Patients: list, create, read, update (partial), archive and restore."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, status

from app.api.deps import MAX_ID, ClinicianUser, CurrentUser, DbDep, PatientId, PatientReader
from app.models.ids import ID_TEXT
from app.models.patient import PatientCreate, PatientPublic, PatientUpdate
from app.models.patient_identity import SEARCH_CHARS, ArchivedFilter, PatientListQuery, PatientSort
from app.store import patient_identity, patient_list, patients

router = APIRouter(prefix="/api/patients", tags=["patients"])


@router.get("", response_model=list[PatientPublic])
def list_patients(
    user: CurrentUser,
    db: DbDep,
    search: Annotated[str, Query(max_length=SEARCH_CHARS, description="part of the name or record number")] = "",
    sort: Annotated[PatientSort, Query(description="'-' first: descending; missing values last")] = "id",
    archived: Annotated[ArchivedFilter | None, Query(description="exclude (default), include or only")] = None,
    clinician_id: Annotated[
        int | None, ID_TEXT, Query(ge=1, le=MAX_ID, description="only the patients of this responsible clinician")
    ] = None,
    include_archived: Annotated[bool, Query(description="also archived ones (archived=include)")] = False,
) -> list[PatientPublic]:
    """The patients (a patient account: only its own), searched, filtered and sorted."""
    only = user.patient_id if user.role == "patient" else None
    if user.role == "patient" and only is None:
        return []
    which = archived or ("include" if include_archived else "exclude")
    query = PatientListQuery(search=search, sort=sort, archived=which, clinician_id=clinician_id)
    rows = patient_list.list_patients(db, query, only)
    ids = {r.patient.responsible_clinician_id for r in rows if r.patient.responsible_clinician_id is not None}
    names = patient_identity.clinician_names(db, ids)
    return [
        patients.to_public(r.patient, r.last_session_at, names.get(r.patient.responsible_clinician_id or 0))
        for r in rows
    ]


@router.post("", response_model=PatientPublic, status_code=status.HTTP_201_CREATED)
def create_patient(data: PatientCreate, user: ClinicianUser, db: DbDep) -> PatientPublic:
    return patients.to_public(patients.create_patient(db, data, user.username))


@router.get("/{patient_id}", response_model=PatientPublic)
def read_patient(patient_id: PatientId, _: PatientReader, db: DbDep) -> PatientPublic:
    return patients.to_public(patients.get_patient(db, patient_id))


@router.patch("/{patient_id}", response_model=PatientPublic)
def update_patient(patient_id: PatientId, data: PatientUpdate, _: ClinicianUser, db: DbDep) -> PatientPublic:
    """Change only the fields given; the result is validated as a whole. Archived patients are read-only (409)."""
    return patients.to_public(patients.update_patient(db, patient_id, data))


@router.post("/{patient_id}/archive", response_model=PatientPublic)
def archive_patient(patient_id: PatientId, _: ClinicianUser, db: DbDep) -> PatientPublic:
    """Archive: hidden from the default list and read-only; nothing is deleted."""
    return patients.to_public(patients.set_archived(db, patient_id, True))


@router.post("/{patient_id}/restore", response_model=PatientPublic)
def restore_patient(patient_id: PatientId, _: ClinicianUser, db: DbDep) -> PatientPublic:
    return patients.to_public(patients.set_archived(db, patient_id, False))
