"""Patients: the arm, the shoulder in the robot base frame, the affected side, the range of motion, notes."""

from __future__ import annotations

import math
from datetime import date, datetime
from typing import Literal, Self, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from app.models.common import DisplayName, Finite
from app.models.ids import StrictId
from app.models.patient_identity import (
    DIAGNOSIS_CHARS,
    MAX_AGE_YEARS,
    RECORD_NUMBER_CHARS,
    DateOfBirth,
    Diagnosis,
    RecordNumber,
    SurgeryDate,
)
from app.models.threshold import ThresholdBase, ThresholdStored
from controller.body_size import BodyMass, UpperArmLength
from controller.control.config import Matrix3, PatientPlacement, Vector3
from controller.errors import KinematicsError
from controller.rotations import check_rotation
from controller.safety import RangeOfMotion as ControllerRangeOfMotion

# The thesis's feasible shoulder ranges in degrees (strain maps cover them): the controller's default range.
THESIS_ROM = ControllerRangeOfMotion()

Side = Literal["right", "left"]  # the treated shoulder
SIDES: tuple[Side, ...] = get_args(Side)


class AngleRange(BaseModel):
    model_config = ConfigDict(extra="forbid")

    low: Finite = Field(description="lowest allowed angle in degrees")
    high: Finite = Field(description="highest allowed angle in degrees, > low")

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if not self.low < self.high:
            raise ValueError(f"low must be < high, got low={self.low}, high={self.high} deg")
        return self


class RangeOfMotion(BaseModel):
    """The shoulder angles the clinical protocol allows, in degrees, within the thesis's ranges
    (AR -90..90, PE -20..160, SE 0..144). Zone previews and sessions respect it."""

    model_config = ConfigDict(extra="forbid")

    ar_deg: AngleRange = Field(default=AngleRange(low=THESIS_ROM.ar[0], high=THESIS_ROM.ar[1]),
                               description="axial rotation, degrees")  # fmt: skip
    pe_deg: AngleRange = Field(default=AngleRange(low=THESIS_ROM.pe[0], high=THESIS_ROM.pe[1]),
                               description="plane of elevation, degrees")  # fmt: skip
    se_deg: AngleRange = Field(default=AngleRange(low=THESIS_ROM.se[0], high=THESIS_ROM.se[1]),
                               description="shoulder elevation, degrees")  # fmt: skip

    @model_validator(mode="after")
    def _within_thesis(self) -> Self:
        for angle, (lo, hi) in zip(THESIS_ROM._fields, THESIS_ROM, strict=True):
            name = f"{angle}_deg"
            r: AngleRange = getattr(self, name)
            if r.low < lo or r.high > hi:
                raise ValueError(
                    f"the {angle.upper()} range must lie within {lo:g}..{hi:g}°, got {r.low:g}..{r.high:g}° ({name})"
                )
        return self

    def for_controller(self) -> ControllerRangeOfMotion:
        """The controller's RangeOfMotion: (low, high) degrees per angle."""
        return ControllerRangeOfMotion(
            ar=(self.ar_deg.low, self.ar_deg.high), pe=(self.pe_deg.low, self.pe_deg.high),
            se=(self.se_deg.low, self.se_deg.high),
        )  # fmt: skip


class PatientBase(BaseModel):
    """A patient profile: the controller's placement fields (controller.control.config.PatientPlacement: their
    types and bounds come from there) and the clinic's (side, range of motion, notes)."""

    model_config = ConfigDict(extra="forbid")

    name: DisplayName = Field(description="display name or pseudonym: trimmed, 1..200 characters, no control ones")
    upper_arm_length_m: UpperArmLength
    body_mass_kg: BodyMass
    affected_side: Side = Field(description="the treated shoulder")
    p_base_shoulder_m: Vector3 = Field(description="shoulder centre in the robot base frame in m, |p| <= 2")
    R_base_shoulder: Matrix3 = Field(
        default=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
        description="orientation of the shoulder frame in the robot base frame (rotation matrix, rows)",
    )
    range_of_motion: RangeOfMotion = Field(default_factory=RangeOfMotion, description="allowed angles, degrees")
    notes: str = Field(default="", max_length=10000, description="free text")
    # the clinic's identifiers and clinical facts (app.models.patient_identity: their rules)
    record_number: RecordNumber | None = Field(
        default=None, description=f"the hospital's record number: trimmed, 1..{RECORD_NUMBER_CHARS} characters,"
        " unique in the clinic (without case; 409 if another patient has it)",
    )  # fmt: skip
    date_of_birth: DateOfBirth | None = Field(
        default=None, description=f"YYYY-MM-DD: not in the future, at most {MAX_AGE_YEARS} years ago"
    )
    diagnosis: Diagnosis = Field(default="", description=f"free text on one line, at most {DIAGNOSIS_CHARS} characters")
    surgery_date: SurgeryDate | None = Field(
        default=None, description="YYYY-MM-DD: not before the date of birth, at most a year ahead"
    )
    responsible_clinician_id: StrictId | None = Field(
        default=None, description="the responsible clinician: an active clinician account's id (GET /api/clinicians)"
    )

    @field_validator("surgery_date")
    @classmethod
    def _surgery_after_birth(cls, value: date | None, info: ValidationInfo) -> date | None:
        born = info.data.get("date_of_birth")
        if value is not None and born is not None and value < born:
            raise ValueError(f"{value.isoformat()} is before the date of birth ({born.isoformat()})")
        return value

    @field_validator("p_base_shoulder_m")
    @classmethod
    def _within_reach(cls, p: Vector3) -> Vector3:
        if math.hypot(*p) > 2.0:
            raise ValueError(f"must be within 2 m of the robot base, got |p| = {math.hypot(*p):.3g} m")
        return p

    @field_validator("R_base_shoulder")
    @classmethod
    def _rotation(cls, R: Matrix3) -> Matrix3:
        try:
            check_rotation(R, "R_base_shoulder")
        except KinematicsError as exc:
            raise ValueError(str(exc)) from exc
        return R


class PatientCreate(PatientBase):
    threshold: ThresholdBase | None = Field(default=None, description="initial threshold (kept in the history)")


class PatientUpdate(BaseModel):
    """Partial update: only the fields given change (the result is validated as a whole)."""

    model_config = ConfigDict(extra="forbid")

    name: DisplayName | None = None
    upper_arm_length_m: UpperArmLength | None = None
    body_mass_kg: BodyMass | None = None
    affected_side: Side | None = None
    p_base_shoulder_m: Vector3 | None = Field(default=None, description="m, robot base frame")
    R_base_shoulder: Matrix3 | None = Field(default=None, description="rotation matrix, rows")
    range_of_motion: RangeOfMotion | None = Field(default=None, description="degrees")
    notes: str | None = Field(default=None, max_length=10000)
    record_number: RecordNumber | None = Field(default=None, description="null: none")
    date_of_birth: DateOfBirth | None = Field(default=None, description="YYYY-MM-DD; null: unknown")
    diagnosis: Diagnosis | None = None
    surgery_date: SurgeryDate | None = Field(default=None, description="YYYY-MM-DD; null: none")
    responsible_clinician_id: StrictId | None = Field(default=None, description="null: none")


class PatientPublic(PatientBase):
    id: int
    name: str = Field(description="display name or pseudonym")  # as stored: a record older than the rule still lists
    threshold: ThresholdStored | None = Field(description="the current threshold (null: none set yet)")
    # as stored: checked when written (a date of birth may pass 120 years later)
    date_of_birth: date | None = Field(description="YYYY-MM-DD")
    surgery_date: date | None = Field(description="YYYY-MM-DD")
    archived: bool
    responsible_clinician: str | None = Field(description="the responsible clinician's username (null: none)")
    last_session_at: datetime | None = Field(description="UTC: when the patient's latest session started")
    created_at: datetime = Field(description="UTC")
    updated_at: datetime = Field(description="UTC")


# The fields the control process takes (app.store.patients.control_profile sends exactly these; a test checks that
# PatientBase has each of them).
PLACEMENT_FIELDS: tuple[str, ...] = tuple(PatientPlacement.model_fields)
