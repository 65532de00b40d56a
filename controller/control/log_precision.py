"""The precision the session log keeps per field of its JSON topics: decimals, in the field's unit.

Every value is rounded to a step finer than what measures or uses it (docs/logs.md, "Precision kept": the table
and its reasons), so no figure computed from a log changes: joint angles to 1e-6 rad (1 um at the elbow), joint
torques to 1e-3 Nm commanded and 1e-2 Nm measured, shoulder angles to 1e-4 deg, strain to 1e-4 %, forces to
1e-2 N, moments to 1e-3 Nm, shoulder torques to 1e-4 Nm, tick times to 1 us. Rounded, the decimal text of a number
is short and repeats from tick to tick, and the zstd chunks shrink to less than half (python -m bench.log_size).

A field of a topic not in the table (a topic added later) is written at full precision.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

# topic -> field -> decimals (a nested message: a mapping of its own fields)
DECIMALS: dict[str, dict[str, Any]] = {
    "/joint_state": {"q": 6, "dq": 4, "tau_cmd": 3, "tau_measured": 2},
    "/shoulder/angles": {"actual": 4, "reference": 4, "reference_raw": 4},
    "/strain": {"tendons": 4, "combined": 4},
    "/safety": {"maps": {"ar": 4, "weight": 4, "point": 3}},
    "/wrench": {"force": 2, "torque": 3, "gravity_force": 2, "gravity_torque": 3},
    "/shoulder/torques": {"tau": 4},
    "/timing": {"tick_us": 0, "late_us": 0},
    "/patient/truth": {"alpha": 4, "tau_patient": 4},
    "/robot/link": {"answer_late_us": 0},
}


def _round(value: Any, spec: Any) -> Any:
    if isinstance(spec, int):
        if isinstance(value, float):
            return round(value, spec)
        if isinstance(value, list | tuple):
            return [round(v, spec) if isinstance(v, float) else v for v in value]
        return value
    if isinstance(spec, Mapping):
        if isinstance(value, list):
            return [_round_fields(v, spec) if isinstance(v, Mapping) else v for v in value]
        if isinstance(value, Mapping):
            return _round_fields(value, spec)
    return value


def _round_fields(message: Mapping[str, Any], spec: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (_round(v, spec[k]) if k in spec else v) for k, v in message.items()}


def rounded(topic: str, message: Mapping[str, Any]) -> Mapping[str, Any]:
    """The message with its fields rounded to the topic's precision (DECIMALS); the same object if none."""
    spec = DECIMALS.get(topic)
    return message if spec is None else _round_fields(message, spec)
