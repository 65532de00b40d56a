"""The audit trail as the API gives it (GET /api/audit): who, when (UTC), what (action), on what (target), the
old and new values."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, Field


class AuditTarget(BaseModel):
    type: str = Field(description="patient | session | maps | user | ...")
    id: int | None = Field(description="its id (none for a failed login of an unknown account)")


class AuditEntryPublic(BaseModel):
    id: int
    when: datetime = Field(description="UTC")
    who: str = Field(description="the account's username, or 'server' for what no account did")
    who_id: int | None = Field(description="the account's id")
    action: str = Field(description="e.g. patient.update, threshold.set, maps.delete, session.stop, login.failed")
    target: AuditTarget
    patient_id: int | None = Field(description="the patient concerned, if any")
    old: Any = Field(description="the values before (the changed fields), or none")
    new: Any = Field(description="the values after, or none")
    detail: dict[str, Any] | None = Field(description="e.g. the reason given, the address of a login")
