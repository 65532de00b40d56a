"""Patients: create, read, update (partial), list, archive. Thresholds live on the patient, changes in history."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ValidationError
from sqlalchemy import select, update
from sqlalchemy.orm import Session, object_session

from app.core.errors import Conflict, InvalidInput, NotFound, plain_message
from app.models.patient import PLACEMENT_FIELDS, PatientBase, PatientCreate, PatientPublic, PatientUpdate
from app.models.threshold import ThresholdBase
from app.store.patient_identity import check_identity, clinician_names
from app.store.patient_list import last_session_starts
from app.store.tables import Patient, ThresholdChange, utc_now

_BASE_FIELDS = tuple(PatientBase.model_fields)
_DATE_FIELDS = ("date_of_birth", "surgery_date")  # stored as dates (the Date column), not as JSON's text

_UNKNOWN: Any = object()


def to_public(
    p: Patient, last_session_at: datetime | None = _UNKNOWN, clinician: str | None = _UNKNOWN
) -> PatientPublic:
    """The API's view of `p`; `last_session_at` and `clinician` (the responsible clinician's username) are read
    from the store when not given (the list gives them, read for all rows at once)."""
    db = object_session(p)
    if last_session_at is _UNKNOWN:
        last_session_at = last_session_starts(db, [p.id]).get(p.id) if db is not None else None
    if clinician is _UNKNOWN:
        rid = p.responsible_clinician_id
        clinician = clinician_names(db, {rid}).get(rid) if db is not None and rid is not None else None
    data: dict[str, Any] = {f: getattr(p, f) for f in _BASE_FIELDS}
    data.update(id=p.id, threshold=p.threshold, archived=p.archived, created_at=p.created_at, updated_at=p.updated_at,
                responsible_clinician=clinician, last_session_at=last_session_at)  # fmt: skip
    return PatientPublic.model_validate(data)


def _stored(model: BaseModel, **kwargs: Any) -> dict[str, Any]:
    """`model`'s fields as the columns take them: JSON's forms, but dates as dates."""
    fields = model.model_dump(mode="json", **kwargs)
    dates = model.model_dump(include=set(_DATE_FIELDS) & set(fields))
    return fields | dates


def get_patient(db: Session, patient_id: int) -> Patient:
    patient = db.get(Patient, patient_id)
    if patient is None:
        raise NotFound(f"no patient {patient_id}", field="patient_id")
    return patient


def get_active_patient(db: Session, patient_id: int) -> Patient:
    """The patient, if not archived (archived records are read-only): Conflict otherwise."""
    patient = get_patient(db, patient_id)
    if patient.archived:
        raise Conflict(f"patient {patient_id} is archived (read-only); restore it first", field="patient_id")
    return patient


def list_patients(db: Session, include_archived: bool = False, only_id: int | None = None) -> list[Patient]:
    query = select(Patient).order_by(Patient.id)
    if not include_archived:
        query = query.where(Patient.archived.is_(False))
    if only_id is not None:
        query = query.where(Patient.id == only_id)
    return list(db.scalars(query))


def create_patient(db: Session, data: PatientCreate, by: str) -> Patient:
    fields = _stored(data, exclude={"threshold"})
    check_identity(db, fields)
    patient = Patient(**fields, threshold=None, archived=False)
    db.add(patient)
    db.flush()
    if data.threshold is not None:
        _record_threshold(db, patient, data.threshold, by, "initial threshold")
    db.commit()
    return patient


def update_patient(db: Session, patient_id: int, data: PatientUpdate) -> Patient:
    patient = get_active_patient(db, patient_id)
    changes = _stored(data, exclude_unset=True)
    merged = {f: getattr(patient, f) for f in _BASE_FIELDS} | changes
    try:
        checked = _stored(PatientBase.model_validate(merged))
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(map(str, err["loc"]))
        raise InvalidInput(f"{field}: {plain_message(str(err['msg']))}", field=f"body.{field}") from exc
    # only what changes: a form that sends the stored clinician back (deactivated since) is no new assignment
    check_identity(db, {k: checked[k] for k in changes if checked[k] != getattr(patient, k)}, patient.id)
    for name in changes:
        setattr(patient, name, checked[name])
    patient.updated_at = utc_now()
    db.commit()
    return patient


def set_archived(db: Session, patient_id: int, archived: bool) -> Patient:
    patient = get_patient(db, patient_id)
    patient.archived = archived
    patient.updated_at = utc_now()
    db.commit()
    return patient


def set_threshold(db: Session, patient_id: int, value: ThresholdBase, by: str, reason: str) -> Patient:
    """A new threshold, with its history entry (old -> new). Concurrent changes of one patient are serialised:
    the no-op UPDATE first takes SQLite's write lock (others wait, busy_timeout), and the current threshold is
    read only then, so every entry's old is the previous entry's new (50 concurrent changes broke that chain
    when the read came first)."""
    db.execute(update(Patient).where(Patient.id == patient_id).values(updated_at=Patient.updated_at))
    patient = get_active_patient(db, patient_id)
    db.refresh(patient)
    _record_threshold(db, patient, value, by, reason)
    db.commit()
    return patient


def _record_threshold(db: Session, patient: Patient, value: ThresholdBase, by: str, reason: str) -> None:
    new = ThresholdBase.model_validate(value.model_dump()).model_dump(mode="json")
    db.add(ThresholdChange(patient_id=patient.id, changed_by=by, old=patient.threshold, new=new, reason=reason))
    patient.threshold = new
    patient.updated_at = utc_now()


def threshold_history(db: Session, patient_id: int) -> list[ThresholdChange]:
    get_patient(db, patient_id)
    query = select(ThresholdChange).where(ThresholdChange.patient_id == patient_id).order_by(ThresholdChange.id)
    return list(db.scalars(query))


def last_threshold_change(db: Session, patient_id: int) -> ThresholdChange | None:
    query = select(ThresholdChange).where(ThresholdChange.patient_id == patient_id)
    return db.scalar(query.order_by(ThresholdChange.id.desc()).limit(1))


def control_profile(patient: Patient, log_patient_name: bool = False) -> dict[str, Any]:
    """The patient as the control process takes it: exactly the fields of
    controller.control.config.PatientPlacement (which forbids any other), read from the stored patient. Its
    name goes into the session log (its config and metadata): "patient <id>", or the patient's name where
    `log_patient_name` (the server's setting, CUFFGUARD_LOG_PATIENT_NAME)."""
    profile = {name: getattr(patient, name) for name in PLACEMENT_FIELDS}
    return profile | {"name": patient.name if log_patient_name else f"patient {patient.id}"}
