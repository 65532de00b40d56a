"""Reading a session log back: every message by topic, the metadata and attachments, and the summary.

Reads the file as a stream of records (controller.logs.open_log, mcap's StreamReader), so a log whose process was
killed (no summary, no footer, maybe a torn last chunk) is read up to its last complete chunk; `truncated` says
so. For analysis, controller.logs gives every topic as numpy arrays or a DataFrame.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controller.control.guidance_metrics import guidance_figures
from controller.logs.reader import LogReadError, open_log

__all__ = ["LogReadError", "SessionLogData", "read_log", "summarize"]


@dataclass
class SessionLogData:
    """A session log in memory. messages: topic -> list of (log time in ns, decoded dict), in file order."""

    path: Path
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, dict[str, Any]]]] = field(default_factory=lambda: defaultdict(list))
    truncated: bool = True

    def times_s(self, topic: str) -> np.ndarray:
        """(n,) log times of a topic in seconds since the session's start."""
        start = int(self.metadata.get("session", {}).get("start_ns", "0"))
        return np.array([t for t, _ in self.messages.get(topic, [])], dtype=np.int64).astype(float) / 1e9 - start / 1e9

    def field(self, topic: str, name: str) -> np.ndarray:
        """(n, ...) one field of every message of a topic, as an array."""
        return np.array([m[name] for _, m in self.messages.get(topic, [])], dtype=float)


def read_log(path: str | Path) -> SessionLogData:
    """Read a session log (complete or truncated; any version: controller.logs reads them) with its JSON topics
    and the arm poses. Raises LogReadError for a missing or foreign file."""
    log = open_log(path)
    data = SessionLogData(Path(path), metadata=log.metadata, truncated=not log.complete)
    data.attachments = {name: body for name, (_, _, body) in log.attachments.items()}
    for topic, info in log.topics.items():
        if info.encoding == "json" or info.schema == "foxglove.PoseInFrame":
            data.messages[topic] = log.dicts(topic)
    return data


def summarize(data: SessionLogData) -> dict[str, Any]:
    """The session in figures: duration, ticks, deadline misses, time in unsafe zones, maximum strain, maximum
    guiding shoulder torques, range of motion covered, safe-state entries, and the guidance: zone entries and
    exits, time guided, depth past the safe reference, guiding torque (guidance_metrics.GuidanceFigures); of a
    registration session (mode transparent) also the shoulder fit ("registration", registration_summary)."""
    t = data.times_s("/safety")
    unsafe = np.array([m["unsafe"] for _, m in data.messages.get("/safety", [])], dtype=bool)
    dt = np.diff(t, append=t[-1] + (np.median(np.diff(t)) if len(t) > 1 else 0.0)) if len(t) else np.zeros(0)
    angles = data.field("/shoulder/angles", "actual")
    tau = data.field("/shoulder/torques", "tau")
    combined = data.field("/strain", "combined")
    timing = data.messages.get("/timing", [])
    events = [m for _, m in data.messages.get("/events", [])]
    names = ("AR", "PE", "SE")
    raw = data.field("/shoulder/angles", "reference_raw")
    n = min(len(t), len(angles), len(tau))
    safety = [m for _, m in data.messages.get("/safety", [])]
    outside = (
        np.array([m["outside_rom"] for m in safety], dtype=bool) if all("outside_rom" in m for m in safety) else None
    )
    guidance = guidance_figures(
        t[:n], unsafe[:n], angles[:n], raw[:n], tau[:n], None if outside is None else outside[:n]
    ).as_dict()
    session = data.metadata.get("session", {})
    summary = {
        "file": str(data.path),
        "complete": not data.truncated,
        "profile": session.get("profile", ""),
        "scenario": session.get("scenario", ""),
        "threshold": session.get("threshold", ""),
        "duration_s": float(t[-1] - t[0]) if len(t) > 1 else 0.0,
        "ticks": len(t),
        "deadline_misses": int(timing[-1][1]["deadline_misses"]) if timing else 0,
        "scheduling": next((e["reason"] for e in events if e["kind"] == "scheduling"), ""),
        "time_unsafe_s": float(np.sum(dt[unsafe])) if len(t) else 0.0,
        "fraction_unsafe": float(np.mean(unsafe)) if len(unsafe) else 0.0,
        "max_strain_percent": float(np.max(combined)) if len(combined) else 0.0,
        "max_strain_percent_by_tendon": _peak_by_tendon(data),
        "max_shoulder_torque_nm": {
            n: float(np.max(np.abs(tau[:, k]))) if len(tau) else 0.0 for k, n in enumerate(names)
        },
        "range_of_motion_deg": {
            n: [float(np.min(angles[:, k])), float(np.max(angles[:, k]))] if len(angles) else []
            for k, n in enumerate(names)
        },
        "safe_state_entries": [e["reason"] for e in events if e["kind"] == "safe_state"],
        "stop_reason": next((e["reason"] for e in reversed(events) if e["kind"] == "stop"), ""),
        "guidance": guidance,
    }
    if session.get("mode") == "transparent":  # a registration session: the shoulder fit of its elbow path
        summary["registration"] = _registration(data)
    return summary


def _peak_by_tendon(data: SessionLogData) -> dict[str, float]:
    """The highest strain (%) of each tendon at the arm's poses; names from the first zone set attached (the
    maps' tendons, in the order of /strain's values). Empty when the log has neither."""
    per = data.field("/strain", "tendons")
    zones = sorted(name for name in data.attachments if name.startswith("zones-"))
    try:
        tendons = json.loads(data.attachments[zones[0]])["tendons"] if zones else []
    except (KeyError, ValueError, TypeError):
        tendons = []
    if not len(per) or per.ndim != 2 or len(tendons) != per.shape[1]:
        return {}
    return {str(name): float(v) for name, v in zip(tendons, np.max(per, axis=0), strict=True)}


def _registration(data: SessionLogData) -> dict[str, Any]:
    """registration_summary of the log's elbow path (/arm/actual), beside the placement the session ran with."""
    from controller.control.registration_summary import registration_summary

    try:
        patient = json.loads(data.attachments["config.json"])["patient"]
        shoulder, length = patient["p_base_shoulder_m"], patient["upper_arm_length_m"]
    except (KeyError, ValueError, TypeError):
        shoulder, length = None, None
    return registration_summary(data.field("/arm/actual", "position").reshape(-1, 3), shoulder, length)
