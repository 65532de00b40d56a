"""The course report's table and the progress chart give each session's date in the clinic's time zone (stored in
UTC): a session late in the evening UTC is the next day in a clinic east of it."""

from __future__ import annotations

from datetime import UTC, datetime

from app.models.progress import ProgressEntry
from app.reports.content import progress_table

ENTRY = ProgressEntry(
    session_id=7, date=datetime(2026, 12, 14, 20, 30, tzinfo=UTC), status="finished", mode="free",
    threshold_percent=2.4, duration_s=30.0, range_covered_deg={"AR": [-10.0, 20.0]}, time_guided_s=1.0,
    time_guided_by_zones_s=1.0, time_at_range_limits_s=0.0, guidance_events=2, guided_exits=2,
    peak_strain_percent=2.6, peak_strain_by_tendon_percent={}, safe_state="",
)  # fmt: skip


def test_the_course_table_dates_a_session_in_the_clinics_zone() -> None:
    header, rows = progress_table([ENTRY], "Asia/Kolkata")  # UTC+05:30: 02:00 on the 15th
    assert rows[0][header.index("date")] == "2026-12-15"
    header, rows = progress_table([ENTRY], "America/New_York")  # UTC-05:00: 15:30 on the 14th
    assert rows[0][header.index("date")] == "2026-12-14"


def test_the_progress_chart_draws_in_any_zone() -> None:
    from app.progress_figure import progress_png

    png = progress_png([ENTRY], "progress", "Asia/Kolkata")
    assert png.startswith(b"\x89PNG") and len(png) > 10_000
