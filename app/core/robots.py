"""The robots a server drives besides the MuJoCo stand-in: one KUKA LBR iiwa over FRI, when configured.

FriRobot  the robot controller's host (only its datagrams are accepted), the UDP port the FRI client listens on
          (the robot application's FRI port) and the send period the robot application is set to. Written in
          settings as HOST[:PORT] (CUFFGUARD_FRI_ROBOT, `cuffguard serve --fri-robot`); the send period in
          CUFFGUARD_FRI_SEND_PERIOD_MS (default 2 ms). Its name ("fri HOST:PORT") is the session's robot: one
          active session per robot.
"""

from __future__ import annotations

from typing import Any, Self

from pydantic import BaseModel, ConfigDict

from controller.control.backend_options import FRI_DEFAULT_PORT, FriOptions

MUJOCO_ROBOT = "mujoco-sim"  # the stand-in's robot name


class FriRobot(BaseModel):
    """A robot over FRI that this server can run sessions on (validated as the session's FriOptions are)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    robot_host: str
    port: int = FRI_DEFAULT_PORT
    send_period_ms: int = 2

    def model_post_init(self, context: Any, /) -> None:
        self.options()  # the same bounds as a session's options: a bad entry is refused when the server starts

    @classmethod
    def parse(cls, text: str, send_period_ms: int | None = None) -> Self:
        """From HOST[:PORT] (an IPv4 address or a host name; FriClient is IPv4). ValueError when malformed."""
        host, sep, port = text.strip().rpartition(":")
        if not sep:
            host, port = port, str(FRI_DEFAULT_PORT)
        if not port.isdigit():
            raise ValueError(f"a FRI robot is HOST[:PORT], got {text!r}")
        extra = {} if send_period_ms is None else {"send_period_ms": send_period_ms}
        return cls(robot_host=host, port=int(port), **extra)

    @property
    def name(self) -> str:
        """The robot's name in sessions: one active session per robot."""
        return f"fri {self.robot_host}:{self.port}"

    @property
    def rate_hz(self) -> float:
        """The control rate its send period gives, Hz."""
        return 1000.0 / self.send_period_ms

    def options(self) -> FriOptions:
        """The session's backend options on this robot."""
        return FriOptions(robot_host=self.robot_host, port=self.port, send_period_ms=self.send_period_ms)
