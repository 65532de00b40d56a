"""Strain thresholds of a patient: overall and per tendon, in percent, with the history of changes."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from app.models.common import StrainPercent
from controller.maps import Tendon
from controller.strain_limits import THRESHOLD_PERCENT, ThresholdPercent

_RANGE = f"{THRESHOLD_PERCENT[0]:g}..{THRESHOLD_PERCENT[1]:g}"


class ThresholdStored(BaseModel):
    """A threshold as stored and shown: a tendon is unsafe above its own value, or above the overall value if it
    has none. Responses use it, so a record set before the clinical range (any value in (0, 100]) still lists;
    what the API takes is ThresholdBase."""

    model_config = ConfigDict(extra="forbid")

    overall_percent: StrainPercent = Field(description="strain threshold in percent for every tendon")
    per_tendon_percent: dict[Tendon, StrainPercent] = Field(
        default_factory=dict, description="per-tendon thresholds in percent; override overall_percent"
    )

    def for_zones(self, tendons: tuple[str, ...]) -> float | dict[str, float]:
        """The threshold in controller.zones' form for maps with these tendons."""
        if not self.per_tendon_percent:
            return self.overall_percent
        return {t: float(self.per_tendon_percent.get(t, self.overall_percent)) for t in tendons}  # type: ignore[call-overload]


class ThresholdBase(ThresholdStored):
    """A threshold the API takes (a patient's, a session's, a running session's new one): every value within the
    clinical range (controller.strain_limits.THRESHOLD_PERCENT, which says why), a number and not a boolean."""

    overall_percent: ThresholdPercent = Field(
        strict=True, description=f"strain threshold in percent for every tendon, {_RANGE} (the clinical range)"
    )
    per_tendon_percent: dict[Tendon, Annotated[ThresholdPercent, Field(strict=True)]] = Field(
        default_factory=dict, description=f"per-tendon thresholds in percent, {_RANGE}; override overall_percent"
    )


class ThresholdSet(ThresholdBase):
    """PUT /api/patients/{id}/threshold."""

    reason: str = Field(default="", max_length=2000, description="why it changed (kept in the history)")


class ThresholdPublic(ThresholdStored):
    patient_id: int
    set_at: datetime = Field(description="when it was set (UTC)")
    set_by: str = Field(description="username of who set it")


class ThresholdChangePublic(BaseModel):
    id: int
    patient_id: int
    changed_at: datetime = Field(description="UTC")
    changed_by: str = Field(description="username")
    old: ThresholdStored | None = Field(description="the threshold before (null: none was set)")
    new: ThresholdStored
    reason: str
