"""The commands a control process takes, by name: the one list shared by the loop and the server's supervisor.

A command is one JSON object over UDP (controller.control.telemetry carries it):
    {"command": "pause"}, {"command": "resume"}, {"command": "stop"}: the operator's commands;
    {"command": "threshold", "threshold": 2.6 | {"supraspinatus": 2.0, ...}}: new zones from the session's maps;
    {"command": "zones", "zones": <a ZoneSet's JSON dict for the session's AR grid>}: a ready zone set.
The builders below make these objects; the loop (controller.control.loop) dispatches on Command.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any


class Command(StrEnum):
    """A command's name (the "command" key). A StrEnum: it is its string on the wire and in comparisons."""

    PAUSE = "pause"
    RESUME = "resume"
    STOP = "stop"
    THRESHOLD = "threshold"
    ZONES = "zones"


COMMANDS: tuple[str, ...] = tuple(c.value for c in Command)
# the operator's commands (no payload), and the zone swaps (a payload: new zones at a tick boundary)
OPERATOR_COMMANDS: tuple[Command, ...] = (Command.PAUSE, Command.RESUME, Command.STOP)
ZONE_COMMANDS: tuple[Command, ...] = (Command.THRESHOLD, Command.ZONES)


def operator_command(name: Command) -> dict[str, Any]:
    """{"command": "pause" | "resume" | "stop"}."""
    if name not in OPERATOR_COMMANDS:
        raise ValueError(f"{name!r} is not an operator command; one of {[c.value for c in OPERATOR_COMMANDS]}")
    return {"command": Command(name).value}


def threshold_command(threshold: float | dict[str, float]) -> dict[str, Any]:
    """New zones for a threshold (percent: one number, or one per tendon), computed from the session's maps."""
    return {"command": Command.THRESHOLD.value, "threshold": threshold}


def zones_command(zones: dict[str, Any]) -> dict[str, Any]:
    """A ready zone set (ZoneSet.to_dict()) for the session's AR grid."""
    return {"command": Command.ZONES.value, "zones": zones}
