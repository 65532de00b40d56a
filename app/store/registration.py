"""Accepting a registration session's shoulder fit into its patient's profile (checked, then applied as a
partial update; the caller records it in the audit trail)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from app.core.errors import Conflict, InvalidInput
from app.models.patient import PatientUpdate
from app.sessions.outcome import log_summary
from app.store import patients, sessions
from app.store.tables import Patient


def registration_of(db: Session, data_dir: Path, patient_id: int, session_id: int) -> dict[str, Any]:
    """The `registration` block of a session's summary, if the session may be accepted for this patient: its
    patient's, a registration session (mode transparent), finished normally, with a good fit. Conflict says why
    not otherwise (the fit's own refusal or reasons included)."""
    row = sessions.get_session(db, session_id)
    if row.patient_id != patient_id:
        raise InvalidInput(f"session {session_id} is patient {row.patient_id}'s, not {patient_id}'s",
                           field="body.session_id")  # fmt: skip
    if row.request.get("mode") != "transparent":
        raise Conflict(f"session {session_id} is no registration session (mode {row.request.get('mode')}, "
                       "not transparent)", field="body.session_id")  # fmt: skip
    if row.status != "finished":
        raise Conflict(f"session {session_id} is {row.status}: only a registration that finished normally is "
                       "accepted", field="body.session_id")  # fmt: skip
    summary = row.summary or log_summary(sessions.log_path(data_dir, row.id), row.id)
    reg = (summary or {}).get("registration")
    if reg is None:
        raise Conflict(f"session {session_id}'s log has no registration", field="body.session_id")
    if reg["fit"] is None:
        raise Conflict(f"session {session_id} gave no shoulder fit: {reg['error']}", field="body.session_id")
    if reg["fit"]["verdict"] != "good":
        raise Conflict(f"session {session_id}'s fit is poor ({'; '.join(reg['fit']['reasons'])}): register again",
                       field="body.session_id")  # fmt: skip
    return dict(reg)


def accept(db: Session, patient: Patient, fit: dict[str, Any], with_length: bool) -> tuple[list[float], float]:
    """Set the patient's shoulder centre (and upper-arm length) to the fit's; (previous centre, previous length)."""
    previous = ([float(v) for v in patient.p_base_shoulder_m], float(patient.upper_arm_length_m))
    update: dict[str, Any] = {"p_base_shoulder_m": tuple(round(float(v), 5) for v in fit["centre_m"])}
    if with_length:
        update["upper_arm_length_m"] = round(float(fit["radius_m"]), 4)
    patients.update_patient(db, patient.id, PatientUpdate.model_validate(update))
    return previous
