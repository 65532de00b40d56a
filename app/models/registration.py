"""Shoulder registration: a clinician accepting the fit of a registration session (mode transparent) into the
patient's profile, and what the acceptance did."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from app.models.patient import PatientPublic


class RegistrationAccept(BaseModel):
    """POST /api/patients/{id}/shoulder-registration."""

    model_config = ConfigDict(extra="forbid")

    session_id: int = Field(ge=1, le=2**62, description="a finished registration session (mode transparent)")
    accept_upper_arm_length: bool = Field(
        default=False,
        description="also take the fitted upper-arm length (the strain maps were scaled to the old one: "
        "generate new ones if it changes much)",
    )
    reason: str = Field(default="", max_length=2000, description="why (kept in the audit trail)")


class RegistrationAccepted(BaseModel):
    """What an acceptance changed (the audit trail keeps the same record)."""

    patient: PatientPublic
    session_id: int
    previous_p_base_shoulder_m: list[float] = Field(description="m, robot base frame")
    p_base_shoulder_m: list[float] = Field(description="m, robot base frame: the fitted shoulder centre")
    previous_upper_arm_length_m: float
    upper_arm_length_m: float = Field(description="m: the fitted one if accepted, else unchanged")
    fit: dict[str, Any] = Field(description="the fit (controller.registration.SphereFit.as_dict)")
    accepted_by: str
    accepted_at: datetime = Field(description="UTC")
