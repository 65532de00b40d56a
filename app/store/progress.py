"""Progress across sessions: each ended session's summary (stored when it ended) as a ProgressEntry."""

from __future__ import annotations

import csv
import io
from typing import Any

from sqlalchemy.orm import Session

from app.models.progress import CSV_COLUMNS, ProgressEntry
from app.models.sessions import ENDED
from app.store.sessions import list_sessions
from app.store.tables import SessionRecord


def _threshold(row: SessionRecord) -> float | None:
    value = (row.request or {}).get("threshold")
    if isinstance(value, dict):
        value = value.get("overall_percent")
    return float(value) if isinstance(value, int | float) else None


def entry(row: SessionRecord, summary: dict[str, Any]) -> ProgressEntry:
    g = summary.get("guidance") or {}
    return ProgressEntry(
        session_id=row.id,
        date=row.started_at or row.created_at,
        status=row.status,
        mode=str((row.request or {}).get("mode", "")),
        threshold_percent=_threshold(row),
        duration_s=float(summary.get("duration_s", 0.0)),
        range_covered_deg={k: [float(x) for x in v] for k, v in summary.get("range_of_motion_deg", {}).items() if v},
        time_guided_s=float(g.get("time_guided_s", summary.get("time_unsafe_s", 0.0))),
        time_guided_by_zones_s=g.get("time_in_zones_s"),
        time_at_range_limits_s=g.get("time_at_range_limits_s"),
        guidance_events=int(g.get("entries", 0)),
        guided_exits=int(g.get("exits", 0)),
        peak_strain_percent=float(summary.get("max_strain_percent", 0.0)),
        peak_strain_by_tendon_percent=dict(summary.get("max_strain_percent_by_tendon", {})),
        safe_state=str((summary.get("safe_state_entries") or [""])[0]),
    )


def progress(db: Session, patient_id: int) -> list[ProgressEntry]:
    """The patient's ended sessions with a summary, oldest first."""
    return [entry(r, r.summary) for r in list_sessions(db, patient_id) if r.status in ENDED and r.summary]


def progress_csv(entries: list[ProgressEntry]) -> str:
    """The entries as CSV (CSV_COLUMNS; empty cells for what a log does not say), for spreadsheets."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for e in entries:
        rom = e.range_covered_deg
        lohi = [f"{v:.1f}" for angle in ("AR", "PE", "SE") for v in rom.get(angle, [])] if len(rom) == 3 else [""] * 6
        writer.writerow([
            e.session_id, e.date.isoformat(), e.status, e.mode, e.threshold_percent, f"{e.duration_s:.2f}", *lohi,
            f"{e.time_guided_s:.2f}", e.time_guided_by_zones_s, e.time_at_range_limits_s, e.guidance_events,
            e.guided_exits, f"{e.peak_strain_percent:.3f}", e.safe_state,
        ])  # fmt: skip
    return out.getvalue()
