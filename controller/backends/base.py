"""The backend contract: what the control process reads from and sends to a robot, real or simulated.

Modelled on KUKA FRI in torque mode: each cycle the backend gives the measured joint state; the
command is a joint torque added ON TOP of the robot's own gravity compensation (the KUKA controller
compensates the robot and its configured load; a simulated backend does it itself). A FRI backend
implements the same Protocol: step() then waits for the next FRI cycle instead of advancing physics.
What only some backends have is a Protocol of its own, which the loop checks with isinstance: SimulationTruth (the
simulator's ground truth, logged), RobotLink (a robot's clock and link: the deadline and the link's status, logged).
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np


class RobotState(NamedTuple):
    """One measurement. t: time since the backend started, s; q (7,) rad; dq (7,) rad/s;
    tau_measured (7,) Nm: joint torques measured (sim: the motor torques applied, gravity compensation
    included, as the iiwa's torque sensors would report the total)."""

    t: float
    q: np.ndarray
    dq: np.ndarray
    tau_measured: np.ndarray


@runtime_checkable
class Backend(Protocol):
    """A robot to control at a fixed period `dt` (s)."""

    @property
    def dt(self) -> float:
        """Control period, s."""
        ...

    def read_state(self) -> RobotState:
        """The latest measured state (does not advance time)."""
        ...

    def send_command(self, tau_cmd: np.ndarray) -> None:
        """Set tau_cmd (7,) Nm, added to gravity compensation, for the next step(); BackendError if invalid."""
        ...

    def step(self) -> None:
        """Sim: advance one control period with the last command. Real robot: wait for the next cycle."""
        ...

    def close(self) -> None:
        """Release the robot (real: stop the FRI session; sim: free the simulation). Idempotent."""
        ...


@runtime_checkable
class SimulationTruth(Protocol):
    """A simulated backend's ground truth (what a real robot cannot know), which the session log records."""

    def truth(self) -> dict[str, Any]:
        """At least alpha_deg (3,) [AR, PE, SE] in degrees and tau_patient_Nm (3,) Nm: the simulated patient's
        shoulder angles and the torques they apply (see MujocoBackend.truth for the rest)."""
        ...


@runtime_checkable
class RobotLink(Protocol):
    """A backend paced by a real robot's clock over a network link (FRI): step() waits for the robot's next
    message, so the loop takes its deadline from the link instead of a local schedule, and logs the link."""

    def answer_late_s(self) -> float:
        """How late the last command went out, s: from the arrival of the robot's message it answers to its
        sending; 0.0 before the first answer."""
        ...

    def link_status(self) -> dict[str, Any]:
        """The link's state for the log's /robot/link topic (controller.control.messages.RobotLinkStatus): the
        robot's session state, connection quality and safety state, and the counts of lost, late and refused
        datagrams so far."""
        ...
