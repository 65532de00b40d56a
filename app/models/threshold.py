"""Strain thresholds of a patient: overall and per tendon, in percent, with the history of changes."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from app.models.common import StrainPercent
from controller.maps import Tendon


class ThresholdBase(BaseModel):
    """A threshold: a tendon is unsafe above its own value, or above the overall value if it has none."""

    model_config = ConfigDict(extra="forbid")

    overall_percent: StrainPercent = Field(description="strain threshold in percent for every tendon, (0, 100]")
    per_tendon_percent: dict[Tendon, StrainPercent] = Field(
        default_factory=dict, description="per-tendon thresholds in percent, (0, 100]; override overall_percent"
    )

    def for_zones(self, tendons: tuple[str, ...]) -> float | dict[str, float]:
        """The threshold in controller.zones' form for maps with these tendons."""
        if not self.per_tendon_percent:
            return self.overall_percent
        return {t: float(self.per_tendon_percent.get(t, self.overall_percent)) for t in tendons}  # type: ignore[call-overload]


class ThresholdSet(ThresholdBase):
    """PUT /api/patients/{id}/threshold."""

    reason: str = Field(default="", max_length=2000, description="why it changed (kept in the history)")


class ThresholdPublic(ThresholdBase):
    patient_id: int
    set_at: datetime = Field(description="when it was set (UTC)")
    set_by: str = Field(description="username of who set it")


class ThresholdChangePublic(BaseModel):
    id: int
    patient_id: int
    changed_at: datetime = Field(description="UTC")
    changed_by: str = Field(description="username")
    old: ThresholdBase | None = Field(description="the threshold before (null: none was set)")
    new: ThresholdBase
    reason: str
