"""Shoulder registration: a clinician accepts a registration session's fit into the patient's profile."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import ClinicianUser, ContextDep, DbDep, PatientId
from app.core.audit import audit
from app.models.registration import RegistrationAccept, RegistrationAccepted
from app.store import patients, registration
from app.store.tables import utc_now

router = APIRouter(prefix="/api/patients", tags=["patients"])


@router.post(
    "/{patient_id}/shoulder-registration",
    response_model=RegistrationAccepted,
    responses={409: {"description": "not a finished registration with a good fit"}},
)
def accept_registration(
    patient_id: PatientId, data: RegistrationAccept, user: ClinicianUser, context: ContextDep, db: DbDep
) -> RegistrationAccepted:
    """Take the shoulder centre (and with accept_upper_arm_length the upper-arm length) that a registration
    session fitted (a session in mode `transparent`: its summary's `registration`) into the patient's profile.
    The session must be this patient's and `finished`, its fit `good`; 409 says why not (too little motion, a
    poor fit and its reasons, a session that ended in the safe state). The change goes into the audit trail
    (event "shoulder registration accepted": who, the session, the previous and new values, the fit's figures)."""
    patient = patients.get_active_patient(db, patient_id)
    reg = registration.registration_of(db, context.settings.data_dir, patient_id, data.session_id)
    fit = reg["fit"]
    previous_p, previous_length = registration.accept(db, patient, fit, data.accept_upper_arm_length)
    updated = patients.to_public(patients.get_patient(db, patient_id))
    record = RegistrationAccepted(
        patient=updated, session_id=data.session_id, previous_p_base_shoulder_m=previous_p,
        p_base_shoulder_m=list(updated.p_base_shoulder_m), previous_upper_arm_length_m=previous_length,
        upper_arm_length_m=updated.upper_arm_length_m, fit=fit, accepted_by=user.username, accepted_at=utc_now(),
    )  # fmt: skip
    audit(
        context.settings.data_dir, "shoulder registration accepted", patient_id=patient_id,
        session_id=data.session_id, by=user.username, reason=data.reason,
        previous_p_base_shoulder_m=previous_p, p_base_shoulder_m=record.p_base_shoulder_m,
        previous_upper_arm_length_m=previous_length, upper_arm_length_m=record.upper_arm_length_m,
        rms_m=fit["rms_m"], uncertainty_m=fit["uncertainty_m"], n_points=fit["n_points"],
    )  # fmt: skip
    return record
