"""The backend a session runs on and its options: a tagged union on `kind` (pydantic), one model per backend.

MujocoOptions  the stand-in: the simulated patient's scenario and seed.
FriOptions     a KUKA LBR iiwa over FRI 1.15 (controller.backends.fri): where the client listens, which robot it
               accepts, the send period and receive multiplier the robot application is set to, the timeouts.
BackendOptions the union SessionConfig.backend holds; `kind` says which ("mujoco" or "fri").
"""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field

from controller.backends import ScenarioName

FRI_DEFAULT_PORT = 30200  # the robot application's default FRI port (PROTOCOL.md, Transport)
BackendKind = Literal["mujoco", "fri"]
BACKEND_KINDS: tuple[str, ...] = get_args(BackendKind)
Seed = Annotated[int, Field(ge=0, le=2**31, description="varies the simulated patient's moves")]
# a host name or an IPv4/IPv6 address, as a user types it (resolved when the client starts)
Host = Annotated[str, Field(min_length=1, max_length=253, pattern=r"^[A-Za-z0-9.:_-]+$")]


class _Options(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MujocoOptions(_Options):
    """The MuJoCo stand-in with a simulated patient."""

    kind: Literal["mujoco"] = "mujoco"
    scenario: ScenarioName = "exp3"  # the simulated patient's behaviour
    seed: Seed = 0

    @property
    def label(self) -> str:
        """One line for logs and progress: the backend and what it runs."""
        return f"mujoco, scenario {self.scenario}" + (f", seed {self.seed}" if self.seed else "")


class FriOptions(_Options):
    """A real robot over FRI in torque mode (the robot application runs joint impedance control, docs/robot.md).

    The client binds `port` on all interfaces and answers the robot's monitoring messages; with `robot_host` it
    accepts datagrams from that host only. send_period_ms and receive_multiplier are what the robot application is
    set to: the session's control period is their product, and a robot that reports other values is refused at the
    start. timeout_periods: no monitoring message for this many send periods is a fault (the safe state);
    connect_timeout_s: the robot must reach COMMANDING_ACTIVE within this after the client starts.
    """

    kind: Literal["fri"] = "fri"
    robot_host: Host | None = None  # None: answer whoever sent the last monitoring message
    port: Annotated[int, Field(ge=1, le=65535)] = FRI_DEFAULT_PORT  # UDP, the client's (robot side: the same)
    send_period_ms: Annotated[int, Field(ge=1, le=5)] = 2  # the robot's monitoring period, ms
    receive_multiplier: Annotated[int, Field(ge=1, le=5)] = 1  # answer every n-th monitoring message
    timeout_periods: Annotated[int, Field(ge=2, le=100)] = 5  # silence of this many send periods: fault
    connect_timeout_s: Annotated[float, Field(gt=0, le=600, allow_inf_nan=False)] = 30.0
    command_mode: Literal["torque"] = "torque"  # joint torques on top of the robot's own gravity compensation

    @property
    def period_s(self) -> float:
        """The control period: one answer per receive_multiplier monitoring messages, s."""
        return self.send_period_ms * self.receive_multiplier * 1e-3

    @property
    def timeout_s(self) -> float:
        """No monitoring message for this long is a fault, s."""
        return self.timeout_periods * self.send_period_ms * 1e-3

    @property
    def label(self) -> str:
        """One line for logs and progress: the backend and where it listens."""
        return f"fri, port {self.port}, robot {self.robot_host or 'any host'}, send period {self.send_period_ms} ms"


BackendOptions = Annotated[MujocoOptions | FriOptions, Field(discriminator="kind")]
