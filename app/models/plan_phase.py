"""A phase of a therapy plan's protocol (weeks after surgery, with its range of motion and threshold), and what a
session took from its plan. Apart from app.models.plans so that app.models.sessions can name them (plans import
the session's field types). Weeks are whole weeks after the surgery date (week 0: its first seven days)."""

from __future__ import annotations

from typing import Annotated, Literal, Self, get_args

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.models.patient import RangeOfMotion
from app.models.threshold import ThresholdBase

WEEKS_MAX = 520  # ten years after surgery: a later week is a typing slip, not a protocol
PHASES_MAX = 52
Week = Annotated[int, Field(strict=True, ge=0, le=WEEKS_MAX, description=f"whole weeks after surgery, 0..{WEEKS_MAX}")]

# Where the week a session's phase was chosen by came from: the profile's surgery date, the request's
# week_after_surgery, or neither (the first phase; the session record says so).
WeekSource = Literal["surgery_date", "request", "first_phase"]
WEEK_SOURCES: tuple[WeekSource, ...] = get_args(WeekSource)


class PlanPhase(BaseModel):
    """One phase of a protocol: weeks from_week..to_week after surgery (both included), with its range of motion
    and threshold."""

    model_config = ConfigDict(extra="forbid")

    label: Annotated[str, Field(max_length=200)] = Field(default="", description='e.g. "protection"')
    from_week: Week = Field(description="first week of the phase (0: the week of the surgery)")
    to_week: Week = Field(description="last week of the phase, included; >= from_week")
    range_of_motion: RangeOfMotion = Field(description="the angles this phase allows, degrees")
    threshold: ThresholdBase = Field(description="the strain threshold of this phase, percent")

    @model_validator(mode="after")
    def _weeks_ordered(self) -> Self:
        if self.to_week < self.from_week:
            raise ValueError(f"to_week ({self.to_week}) must not be before from_week ({self.from_week})")
        return self

    def weeks_text(self) -> str:
        return f"weeks {self.from_week}..{self.to_week}" + (f" ({self.label})" if self.label else "")


class PlanApplied(BaseModel):
    """What a session took from its plan (kept in the session record: the plan may change or go later)."""

    model_config = ConfigDict(extra="forbid")

    plan_id: int
    name: str
    week: int | None = Field(description="the week after surgery the phase was chosen by; null: no phases")
    week_source: WeekSource | None = Field(description="where the week came from; null: the plan has no phases")
    phase: PlanPhase | None = Field(description="the phase that set the range and threshold; null: no phases")
    note: str = Field(description="how the phase was chosen, in words (e.g. no surgery date in the profile)")
