"""A patient's strain threshold (overall and per tendon, percent) and the history of its changes."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import ClinicianUser, DbDep, PatientId, PatientReader
from app.core.errors import NotFound
from app.models.threshold import ThresholdBase, ThresholdChangePublic, ThresholdPublic, ThresholdSet, ThresholdStored
from app.store import patients
from app.store.tables import Patient, ThresholdChange

router = APIRouter(prefix="/api/patients/{patient_id}/threshold", tags=["thresholds"])


def _public(patient: Patient, last: ThresholdChange | None) -> ThresholdPublic:
    if patient.threshold is None or last is None:
        raise NotFound(f"patient {patient.id} has no threshold yet; set one with PUT")
    value = ThresholdStored.model_validate(patient.threshold)
    return ThresholdPublic(**value.model_dump(), patient_id=patient.id, set_at=last.changed_at, set_by=last.changed_by)


@router.get("", response_model=ThresholdPublic)
def read_threshold(patient_id: PatientId, _: PatientReader, db: DbDep) -> ThresholdPublic:
    patient = patients.get_patient(db, patient_id)
    return _public(patient, patients.last_threshold_change(db, patient_id))


@router.put("", response_model=ThresholdPublic)
def set_threshold(patient_id: PatientId, data: ThresholdSet, user: ClinicianUser, db: DbDep) -> ThresholdPublic:
    """Set the threshold; the change (who, when, old, new, reason) goes into the history."""
    value = ThresholdBase.model_validate(data.model_dump(exclude={"reason"}))
    patient = patients.set_threshold(db, patient_id, value, user.username, data.reason)
    return _public(patient, patients.last_threshold_change(db, patient_id))


@router.get("/history", response_model=list[ThresholdChangePublic])
def threshold_history(patient_id: PatientId, _: PatientReader, db: DbDep) -> list[ThresholdChangePublic]:
    """Every change, oldest first."""
    return [
        ThresholdChangePublic.model_validate(c, from_attributes=True)
        for c in patients.threshold_history(db, patient_id)
    ]
