"""Accounts and tokens. Roles: clinician (everything), patient (their own record and maps, read-only),
service (scripted sessions; reads patients)."""

from __future__ import annotations

from datetime import datetime
from typing import Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.models.common import Role
from app.models.ids import StrictId


class LoginRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    username: str = Field(min_length=1, max_length=64)
    password: str = Field(min_length=1, max_length=1024)


class Token(BaseModel):
    access_token: str
    token_type: str = "bearer"
    expires_at: datetime = Field(description="UTC")
    role: Role


class UserBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    username: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    role: Role
    patient_id: StrictId | None = Field(default=None, description="the patient of a patient account (required then)")

    @model_validator(mode="after")
    def _patient_link(self) -> Self:
        if (self.role == "patient") != (self.patient_id is not None):
            raise ValueError("patient_id is required for role patient and only for it")
        return self


class UserCreate(UserBase):
    password: str = Field(min_length=8, max_length=1024, description="at least 8 characters")


class UserPublic(UserBase):
    id: int
    created_at: datetime
