"""Therapy plans: a named preset of a session (exercise mode, held angles, stiffness, duration, threshold, range of
motion), of one patient or of the whole clinic (patient_id null), and optionally the phases of a protocol by whole
weeks after surgery, each with the range of motion and the threshold it allows.

A plan sets the range and the threshold either once (`threshold`, `range_of_motion`) or per phase (`phases`), not
both. What needs the store or other fields (held angles required by the mode and inside every range of motion the
plan gives, phases that do not overlap, the patient) is checked by app.store.plan_checks, naming the field.
Angles in degrees, durations in s, strain in percent, weeks whole weeks after the surgery date (week 0: its
first seven days).
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from app.models.common import DisplayName
from app.models.ids import StrictId
from app.models.patient import RangeOfMotion
from app.models.plan_phase import PHASES_MAX, PlanPhase
from app.models.sessions import HeldAr, HeldPe, HeldSe, SessionDuration, Stiffness, StiffnessStored
from app.models.threshold import ThresholdBase
from controller.control.modes import ModeName

PlanText = Annotated[str, Field(max_length=2000)]


class PlanBase(BaseModel):
    """A plan as the API takes it (POST, and PUT which replaces the whole plan)."""

    model_config = ConfigDict(extra="forbid")

    name: DisplayName = Field(description="what the clinic calls it: trimmed, 1..200 characters")
    patient_id: StrictId | None = Field(default=None, description="the patient it is for; null: clinic-wide")
    mode: ModeName = Field(default="free", description="exercise mode")
    mode_ar_deg: HeldAr | None = Field(default=None, description="held AR (fixed_ar), degrees")
    mode_pe_deg: HeldPe | None = Field(default=None, description="held PE (fixed_position), degrees")
    mode_se_deg: HeldSe | None = Field(default=None, description="held SE (fixed_position), degrees")
    stiffness: Stiffness = Field(default_factory=Stiffness)
    duration_s: SessionDuration = Field(description="seconds")
    threshold: ThresholdBase | None = Field(
        default=None, description="percent; null: the phase's, or else the patient's current threshold"
    )
    range_of_motion: RangeOfMotion | None = Field(
        default=None, description="degrees; null: the phase's, or else the patient's own (a session never exceeds it)"
    )
    phases: list[PlanPhase] = Field(
        default_factory=list, max_length=PHASES_MAX, description="by weeks after surgery; none: no phases"
    )
    notes: PlanText = Field(default="", description="free text")


class PlanCreate(PlanBase):
    """POST /api/plans."""


class PlanUpdate(PlanBase):
    """PUT /api/plans/{id}: the whole plan, as for a new one."""


class PlanPublic(PlanBase):
    id: int
    name: str = Field(description="what the clinic calls it")  # as stored
    stiffness: StiffnessStored = Field(default_factory=StiffnessStored)  # type: ignore[assignment]  # as stored
    created_by: str
    created_at: datetime = Field(description="UTC")
    updated_by: str
    updated_at: datetime = Field(description="UTC")
