"""The robot a session request runs on and its backend's fields in the SessionConfig: the MuJoCo stand-in, or the
server's robot over FRI (app.core.robots.FriRobot, when one is configured)."""

from __future__ import annotations

from typing import Any

from app.core.errors import InvalidInput
from app.core.robots import MUJOCO_ROBOT, FriRobot
from app.models.sessions import SessionCreate


def session_backend(data: SessionCreate, fri_robot: FriRobot | None) -> tuple[str, dict[str, Any]]:
    """(the robot's name, the SessionConfig fields backend, rate_hz and realtime) for a request. InvalidInput for
    `fri` on a server without a FRI robot, or with options of the stand-in (scenario, seed) or a simulated clock."""
    if data.backend == "mujoco":
        options = {"kind": "mujoco", "scenario": data.scenario, "seed": data.seed}
        return MUJOCO_ROBOT, {"backend": options, "rate_hz": data.rate_hz, "realtime": data.realtime}
    if fri_robot is None:
        raise InvalidInput(
            "backend: this server has no robot over FRI (start it with --fri-robot HOST[:PORT] or set"
            " CUFFGUARD_FRI_ROBOT; docs/robot.md); use 'mujoco'",
            field="body.backend",
        )
    for name in ("scenario", "seed"):
        if name in data.model_fields_set:
            raise InvalidInput(f"{name}: for the MuJoCo stand-in only (the backend is fri)", field=f"body.{name}")
    if not data.realtime:
        raise InvalidInput("realtime: a robot over FRI runs in real time", field="body.realtime")
    rate_hz = data.rate_hz if "rate_hz" in data.model_fields_set else fri_robot.rate_hz
    return fri_robot.name, {
        "backend": fri_robot.options().model_dump(mode="json"),
        "rate_hz": rate_hz,
        "realtime": True,
    }
