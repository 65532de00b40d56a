"""ReportContent: what a session report or a course report says, independent of its format.

Signed: a report names the account that asked for it and when (in the clinic's time zone, app/reports/clock.py),
and carries the SHA-256 of its content (the text and the charts), so that a printed or filed copy can be matched
against the server's data later.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any
from zoneinfo import ZoneInfo

from app.models.progress import ProgressEntry
from app.reports.clock import clinic_time
from app.store.tables import Patient, SessionRecord, User

Rows = list[tuple[str, str]]
DEFAULT_STIFFNESS = "the defaults (800 / 400 N/m, 30 / 15 Nm/rad)"


@dataclass
class Chart:
    caption: str
    png: bytes


@dataclass
class ReportContent:
    """title; sections: (heading, rows of (label, value)); tables: (heading, header, rows); charts; the signature."""

    title: str
    sections: list[tuple[str, Rows]] = field(default_factory=list)
    tables: list[tuple[str, list[str], list[list[str]]]] = field(default_factory=list)
    charts: list[Chart] = field(default_factory=list)
    signed_by: str = ""
    signed_at: datetime = field(default_factory=lambda: datetime.now(UTC))
    digest: str = ""
    zone: str = "UTC"  # the clinic's time zone (IANA name): the times the report shows

    @property
    def signed_at_text(self) -> str:
        return clinic_time(self.signed_at, self.zone)

    def sign(self, user: User) -> ReportContent:
        """Name the account and time, and compute the content's digest (over everything but the digest)."""
        self.signed_by = f"{user.username} ({user.role})"
        body = json.dumps([self.title, self.sections, self.tables, self.signed_by, self.signed_at.isoformat()])
        h = hashlib.sha256(body.encode())
        for chart in self.charts:
            h.update(chart.png)
        self.digest = h.hexdigest()
        return self


def _rom_text(rom: dict[str, Any]) -> str:
    return ", ".join(f"{k[:2].upper()} {v['low']:g}..{v['high']:g}°" for k, v in rom.items())


def patient_rows(p: Patient) -> Rows:
    return [
        ("Patient", f"{p.name} (id {p.id})"),
        ("Treated side", p.affected_side),
        ("Upper arm", f"{p.upper_arm_length_m:g} m; body mass {p.body_mass_kg:g} kg"),
        ("Range of motion", _rom_text(p.range_of_motion)),
    ]


def _threshold_text(t: Any) -> str:
    if not isinstance(t, dict):
        return "—"
    per = ", ".join(f"{k.replace('_', ' ')} {v:g} %" for k, v in (t.get("per_tendon_percent") or {}).items())
    return f"{t.get('overall_percent', '—')} %" + (f" ({per})" if per else "")


def session_rows(row: SessionRecord, zone: str = "UTC") -> Rows:
    r = row.request or {}
    stiffness = {k: v for k, v in (r.get("stiffness") or {}).items() if v is not None}
    held = ", ".join(
        f"{k[5:7].upper()} {r[k]:g}°" for k in ("mode_ar_deg", "mode_pe_deg", "mode_se_deg") if r.get(k) is not None
    )
    simulated = r.get("backend", "mujoco") == "mujoco" and r.get("scenario")
    return [
        ("Session", f"{row.id}, {row.status}" + (f": {row.reason}" if row.reason else "")),
        ("Started", clinic_time(row.started_at, zone) if row.started_at else "never"),
        *plan_rows(r.get("plan")),
        ("Exercise mode", str(r.get("mode", "")) + (f" (held {held})" if held else "")),
        ("Threshold", _threshold_text(r.get("threshold"))),
        ("Stiffness", ", ".join(f"{k} {v:g}" for k, v in stiffness.items()) or DEFAULT_STIFFNESS),
        ("Robot", f"{row.robot}" + (f", simulated patient {r['scenario']}" if simulated else "")),
        ("Created by", row.created_by),
    ]


def plan_rows(plan: Any) -> Rows:
    """The therapy plan a session was made from (its record's "plan"), if any: its name and id, and the phase."""
    if not isinstance(plan, dict):
        return []
    phase = plan.get("phase")
    weeks = f"; weeks {phase['from_week']}..{phase['to_week']} after surgery" if isinstance(phase, dict) else ""
    label = f" ({phase['label']})" if isinstance(phase, dict) and phase.get("label") else ""
    name = f"{plan.get('name', '?')} (plan {plan.get('plan_id', '?')})"
    return [("Therapy plan", f"{name}{weeks}{label}; {plan.get('note', '')}")]


def figure_rows(summary: dict[str, Any] | None) -> Rows:
    if not summary:
        return [("Figures", "no log yet")]
    g = summary.get("guidance") or {}
    split = ""
    if g.get("time_in_zones_s") is not None:
        split = f" ({g['time_in_zones_s']:.1f} s by strain zones, {g['time_at_range_limits_s']:.1f} s at range limits)"
    peaks = summary.get("max_strain_percent_by_tendon") or {}
    rom = summary.get("range_of_motion_deg") or {}
    torque = summary.get("max_shoulder_torque_nm") or {}
    return [
        ("Duration", f"{summary.get('duration_s', 0):.1f} s" + ("" if summary.get("complete", True) else " (log cut)")),
        (
            "Time guided",
            f"{g.get('time_guided_s', summary.get('time_unsafe_s', 0)):.1f} s{split}; "
            f"{100 * summary.get('fraction_unsafe', 0):.1f} % of the session",
        ),
        ("Zone entries", f"{g.get('entries', 0)}, guided out {g.get('exits', 0)}"),
        (
            "Peak strain",
            f"{summary.get('max_strain_percent', 0):.2f} %"
            + (" (" + ", ".join(f"{k.replace('_', ' ')} {v:.2f} %" for k, v in peaks.items()) + ")" if peaks else ""),
        ),
        ("Range covered", ", ".join(f"{k} {v[0]:.0f}..{v[1]:.0f}°" for k, v in rom.items() if v)),
        ("Largest shoulder torques", ", ".join(f"{k} {v:.1f} Nm" for k, v in torque.items())),
        ("Safe-state entries", "; ".join(summary.get("safe_state_entries") or []) or "none"),
        ("Stopped by", summary.get("stop_reason") or "—"),
    ]


def session_chart(log_path: Path, tmp_dir: Path) -> Chart | None:
    """The thesis-style figure of the session's log (app.log_figure), if the log has enough data."""
    from app.log_figure import plot_session
    from controller.control.log_reader import LogReadError, read_log

    if not log_path.is_file():
        return None
    try:
        data = read_log(log_path)
        with tempfile.TemporaryDirectory(dir=tmp_dir) as folder:
            path = plot_session(data, Path(folder) / "session.png")
            return Chart(
                "The session: the map the patient was guided on most, with the path and the zones; "
                "strain, angles, errors and shoulder torques over time (guided intervals shaded).",
                path.read_bytes(),
            )
    except (LogReadError, KeyError, ValueError):
        return None


def progress_table(entries: list[ProgressEntry], zone: str = "UTC") -> tuple[list[str], list[list[str]]]:
    """The course report's table: one row per session, its date in the clinic's time `zone` (an IANA name)."""
    header = ["session", "date", "status", "threshold", "duration", "range covered", "guided", "entries", "peak strain"]
    rows = [
        [
            str(e.session_id),
            f"{e.date.astimezone(ZoneInfo(zone)):%Y-%m-%d}",
            e.status,
            f"{e.threshold_percent:g} %" if e.threshold_percent is not None else "—",
            f"{e.duration_s:.0f} s",
            ", ".join(f"{k} {v[0]:.0f}..{v[1]:.0f}°" for k, v in e.range_covered_deg.items()),
            f"{e.time_guided_s:.1f} s",
            str(e.guidance_events),
            f"{e.peak_strain_percent:.2f} %",
        ]
        for e in entries
    ]
    return header, rows
