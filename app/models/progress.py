"""A patient's progress across sessions: one entry per ended session, from the summary of its log."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, Field


class ProgressEntry(BaseModel):
    """One session in figures (GET /api/patients/{id}/progress); times in s, angles in degrees, strain in %."""

    session_id: int
    date: datetime = Field(description="when the session started (UTC; created, if it never started)")
    status: str = Field(description="how it ended: finished | failed | safe_state")
    mode: str = Field(description="the exercise mode")
    threshold_percent: float | None = Field(description="the session's overall threshold")
    duration_s: float
    range_covered_deg: dict[str, list[float]] = Field(description="lowest and highest AR, PE, SE reached")
    time_guided_s: float = Field(description="time the arm was guided (unsafe)")
    time_guided_by_zones_s: float | None = Field(description="of it: in strain zones (null: an older log)")
    time_at_range_limits_s: float | None = Field(description="of it: beyond the range of motion (null: an older log)")
    guidance_events: int = Field(description="zone entries")
    guided_exits: int
    peak_strain_percent: float = Field(description="the highest strain of any tendon")
    peak_strain_by_tendon_percent: dict[str, float] = Field(description="per tendon (empty: an older log)")
    safe_state: str = Field(description="the first safe-state entry's reason, or empty")


# The CSV export's columns, in order (GET /api/patients/{id}/progress.csv)
CSV_COLUMNS = (
    "session_id", "date", "status", "mode", "threshold_percent", "duration_s",
    "ar_low_deg", "ar_high_deg", "pe_low_deg", "pe_high_deg", "se_low_deg", "se_high_deg",
    "time_guided_s", "time_guided_by_zones_s", "time_at_range_limits_s", "guidance_events", "guided_exits",
    "peak_strain_percent", "safe_state",
)  # fmt: skip
