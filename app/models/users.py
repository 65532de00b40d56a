"""Accounts and tokens. Roles: clinician (everything), patient (their own record and maps, read-only),
service (scripted sessions; reads patients)."""

from __future__ import annotations

from datetime import datetime
from typing import Self

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from app.core.passwords import MIN_CHARS, password_problem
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
    must_change_password: bool = Field(
        default=False,
        description="the account still has the password the server made: every route but PUT /api/users/me/password"
        " answers 403 until it is changed",
    )


class UserBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    username: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    role: Role
    patient_id: StrictId | None = Field(default=None, description="the patient of a patient account (required then)")
    is_admin: bool = Field(
        default=False, description="the admin right: manage accounts, read the audit trail (clinicians only)"
    )

    @model_validator(mode="after")
    def _patient_link(self) -> Self:
        if (self.role == "patient") != (self.patient_id is not None):
            raise ValueError("patient_id is required for role patient and only for it")
        if self.is_admin and self.role != "clinician":
            raise ValueError("is_admin: only a clinician account may have the admin right")
        return self


class UserCreate(UserBase):
    password: str = Field(
        min_length=MIN_CHARS, max_length=1024,
        description=f"at least {MIN_CHARS} characters, not a common or easily guessed one (app/core/passwords.py)",
    )  # fmt: skip

    @field_validator("password")
    @classmethod
    def _strong(cls, password: str, info: ValidationInfo) -> str:
        problem = password_problem(password, str(info.data.get("username", "")))
        if problem:
            raise ValueError(problem)
        return password


class UserPublic(UserBase):
    id: int
    active: bool = Field(description="false: deactivated (its tokens fail, it cannot log in)")
    must_change_password: bool = Field(description="its password was set by the server or an admin")
    created_at: datetime


class UserUpdate(BaseModel):
    """An admin's change of an account: only the fields given change."""

    model_config = ConfigDict(extra="forbid")

    active: bool | None = Field(default=None, description="false: deactivate (its tokens fail at once)")
    is_admin: bool | None = Field(default=None, description="the admin right (clinician accounts only)")
    password: str | None = Field(
        default=None, min_length=MIN_CHARS, max_length=1024,
        description="reset: a new temporary password; the account must change it at its next login",
    )  # fmt: skip
