"""Times in a report: in the clinic's time zone (Settings.timezone, CUFFGUARD_TIMEZONE), named, from the store's
UTC times."""

from __future__ import annotations

from datetime import datetime
from zoneinfo import ZoneInfo


def clinic_time(at: datetime, zone: str) -> str:
    """`at` (aware) in `zone` (an IANA name) to the minute with the zone's abbreviation: "2026-12-15 04:05 CET"."""
    local = at.astimezone(ZoneInfo(zone))
    return f"{local:%Y-%m-%d %H:%M} {local.tzname() or zone}"
