"""GET /api/sessions/{id}/view: what the patient view draws (static per threshold; telemetry moves on it)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from app.models.threshold import ThresholdStored


class SessionView(BaseModel):
    session_id: int
    patient_id: int
    status: str
    tendons: list[str]
    ar_deg: list[float] = Field(description="the maps' AR axis (one 2D map per value), degrees")
    pe_deg: list[float] = Field(description="PE axis, degrees")
    se_deg: list[float] = Field(description="SE axis, degrees")
    threshold: ThresholdStored = Field(description="the session's current threshold")
    zone_method: str
    range_of_motion: dict[str, list[float]] = Field(description="ar_deg, pe_deg, se_deg: [low, high] degrees")
    strain_max: list[list[list[float]]] = Field(description="[ar][pe][se] max strain over the tendons, percent")
    strain_top: float = Field(description="the largest strain of the set, percent")
    zones: list[list[dict[str, Any]]] = Field(
        description='per AR map, its ellipses {"center": [PE, SE] deg, "A": 2x2}: d^T A d < 1 inside'
    )
