"""The commands a control process takes, by name: the one list shared by the loop and the server's supervisor.

A command is one JSON object over UDP, authenticated (controller.control.telemetry carries it,
controller.control.channel seals and checks it):
    {"command": "pause"}, {"command": "resume"}, {"command": "stop"}: the operator's commands;
    {"command": "threshold", "threshold": 2.6 | {"supraspinatus": 2.0, ...}}: new zones from the session's maps;
    {"command": "zones", "zones": <a ZoneSet's JSON dict for the session's AR grid>}: a ready zone set.
The builders below make these objects; `parse_command` is the receiver's check of one (after its MAC):
exactly these shapes, thresholds finite percent in [0, 100], no NaN or Infinity anywhere. The loop
(controller.control.loop) dispatches on Command.
"""

from __future__ import annotations

import json
import math
from enum import StrEnum
from typing import Any

from controller.errors import ControllerError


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


class CommandError(ControllerError):
    """A command datagram's payload that is not one of the commands above (the message says why)."""


def _no_constants(name: str) -> float:
    raise CommandError(f"{name} is not a number in a command")


_DECODER = json.JSONDecoder(parse_constant=_no_constants)  # made once: json.loads(parse_constant=) makes one a call


def _percent(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CommandError(f"{where} must be a finite number")
    if not 0.0 <= value <= 100.0:
        raise CommandError(f"{where} must be percent strain in [0, 100], got {value!r}")
    return float(value)


def parse_command(payload: bytes) -> dict[str, Any]:
    """The command in `payload` (JSON), checked: CommandError if it is not one of the commands above."""
    try:
        message = _DECODER.decode(payload.decode("utf-8"))
    except CommandError:
        raise
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise CommandError(f"a command is one JSON object: {type(exc).__name__}") from exc
    if not isinstance(message, dict) or message.get("command") not in COMMANDS:
        raise CommandError(f"a command is an object with 'command' one of {list(COMMANDS)}")
    name = Command(message["command"])
    allowed = {"command"} | ({name.value} if name in ZONE_COMMANDS else set())
    if set(message) != allowed:
        raise CommandError(f"{name.value} takes the keys {sorted(allowed)}, got {sorted(message)}")
    if name == Command.THRESHOLD:
        threshold = message["threshold"]
        if isinstance(threshold, dict):
            if not threshold or not all(isinstance(k, str) for k in threshold):
                raise CommandError("a per-tendon threshold is a non-empty object of tendon names")
            message["threshold"] = {k: _percent(v, f"threshold[{k!r}]") for k, v in threshold.items()}
        else:
            message["threshold"] = _percent(threshold, "threshold")
    elif name == Command.ZONES and not isinstance(message["zones"], dict):
        raise CommandError("zones must be a zone set's JSON object")
    return message
