"""FriBackend: a KUKA LBR iiwa over FRI in torque mode, as a Backend (and a RobotLink) for the control loop.

The robot's clock paces the loop: step() waits for the robot's next monitoring message (at most the timeout),
read_state() gives its measurements, send_command() answers it at once with the joint torques (on top of the
robot's own gravity compensation; the joint position sent with them is the robot's interpolated one, as FRI
requires: controller.backends.fri.client). The first read_state() waits for the robot to reach
COMMANDING_ACTIVE (at most connect_timeout_s; the messages that queued before it are dropped), answering the
monitoring states with positions and COMMANDING_WAIT with zero torque, and refuses a robot application set up
otherwise than configured (send period, receive multiplier, torque command mode, joint impedance control).

Faults (BackendError "FRI <reason>: ...", which ends the loop in the safe state with the reason in its log): no
message within timeout_s, a wrong message identifier, undecodable or out-of-order datagrams or lost messages
beyond the client's tolerances (FriClient), and, once commanding: the session leaving COMMANDING_ACTIVE, the
connection quality below GOOD, a safety state other than NORMAL. Single losses, duplicates and one stale datagram
are survived and counted (link_status). Towards the robot, the safe state is to stop commanding: close() closes
the socket, the robot's FRI session ends on its side and its own controller holds the arm (docs/control.md).

Joint velocities are estimated from the measured positions on the robot's clock (velocity.JointVelocityEstimate).
Lateness (answer_late_s): from the arrival of the message answered (when the client received it) to the sending of
the answer. The robot's timestamps are not used for it: what they stamp (the sample or the sending) is the robot's
choice (the emulator's lead their arrival by 0.2-12 ms on a loaded machine), and a client that falls behind is
judged by the robot itself, whose connection quality then drops below GOOD: a fault here.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np

from controller.backends.base import RobotState
from controller.backends.fri.client import FriClient
from controller.backends.fri.errors import FriFault
from controller.backends.fri.protocol import (
    ClientCommandMode,
    ConnectionQuality,
    ControlMode,
    MonitoringMessage,
    SafetyState,
    SessionState,
)
from controller.backends.fri.velocity import JointVelocityEstimate
from controller.errors import BackendError
from controller.robot.description import JOINTS, N_JOINTS, TAU_MAX


class FriBackend:
    """The robot over FRI (a Backend and a RobotLink). port, robot_host: where the client listens and whom it
    accepts (None: any sender); send_period_ms, receive_multiplier: what the robot application is set to (the
    control period is their product); timeout_s: the longest silence once commanding; connect_timeout_s: the
    longest wait for COMMANDING_ACTIVE; max_lost, max_stale, max_undecodable: the client's tolerances
    (FriClient); velocity_cutoff_hz: the velocity filter's; stop: ends the wait for COMMANDING_ACTIVE when set (a
    signal to the control process). OSError if the port cannot be bound."""

    def __init__(
        self,
        port: int,
        robot_host: str | None = None,
        *,
        send_period_ms: int = 2,
        receive_multiplier: int = 1,
        timeout_s: float = 0.01,
        connect_timeout_s: float = 30.0,
        max_lost: int = 2,
        max_stale: int = 2,
        max_undecodable: int = 0,
        velocity_cutoff_hz: float = 40.0,
        stop: threading.Event | None = None,
    ) -> None:
        if not (isinstance(send_period_ms, int) and send_period_ms >= 1):
            raise BackendError(f"send_period_ms must be a whole number of ms >= 1, got {send_period_ms!r}")
        if not (isinstance(receive_multiplier, int) and receive_multiplier >= 1):
            raise BackendError(f"receive_multiplier must be a count >= 1, got {receive_multiplier!r}")
        if not (math.isfinite(connect_timeout_s) and connect_timeout_s > 0.0):
            raise BackendError(f"connect_timeout_s must be a positive number of s, got {connect_timeout_s!r}")
        self._send_period_ms, self._multiplier = send_period_ms, receive_multiplier
        self._dt = send_period_ms * receive_multiplier * 1e-3
        self._connect_timeout_s = float(connect_timeout_s)
        self._stop = stop
        self._client_args: dict[str, Any] = {
            "robot_host": robot_host, "timeout_s": timeout_s, "max_lost": max_lost, "max_stale": max_stale,
            "max_undecodable": max_undecodable,
        }  # fmt: skip
        self._client = self._new_client(port)  # binds the port now: a port in use fails before the session starts
        self._velocity = JointVelocityEstimate(velocity_cutoff_hz)
        self._msg: MonitoringMessage | None = None  # the message being answered
        self._state: RobotState | None = None
        self._t0: float | None = None  # the robot's time of the first commanding message, s
        self._received_local = 0.0  # perf_counter when the message arrived, s
        self._late_s = 0.0
        self.late_answers = 0  # answers sent more than half a period after their message arrived
        self._closed = False

    # --- Backend -----------------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period, s: the send period times the receive multiplier."""
        return self._dt

    @property
    def port(self) -> int:
        """The local UDP port the client listens on."""
        return self._client.port

    def read_state(self) -> RobotState:
        """The measurements of the message being answered: t s (robot clock, from the first commanding
        message), q (7,) rad measured, dq (7,) rad/s estimated, tau_measured (7,) Nm. The first call waits
        for COMMANDING_ACTIVE (BackendError if it does not come, or the robot is set up otherwise)."""
        if self._state is None:
            self._connect()
        assert self._state is not None
        return self._state

    def send_command(self, tau_cmd: object) -> None:
        """Answer the robot's message now with tau_cmd (7,) Nm on top of its gravity compensation. BackendError
        if not 7 finite numbers within the datasheet torques (nothing is sent then), or the link fails."""
        if self._closed:
            raise BackendError("the FRI backend is closed")
        try:
            tau = np.array(tau_cmd, dtype=float)
        except (TypeError, ValueError) as exc:
            raise BackendError(f"tau_cmd must be {N_JOINTS} numbers in Nm: {exc}") from exc
        if tau.shape != (N_JOINTS,) or not np.isfinite(tau).all():
            raise BackendError(f"tau_cmd must be {N_JOINTS} finite numbers in Nm, got {tau_cmd!r}")
        over = np.flatnonzero(np.abs(tau) > TAU_MAX)
        if over.size:
            i = int(over[0])
            raise BackendError(
                f"tau_cmd[{i}] = {tau[i]:.4g} Nm beyond the limit of {JOINTS[i].name}: +-{TAU_MAX[i]:g} Nm"
            )
        self._answer(tau)

    def step(self) -> None:
        """Wait for the robot's next message to answer (receive_multiplier of them), checking each."""
        if self._closed:
            raise BackendError("the FRI backend is closed")
        if self._state is None:
            self._connect()
            return
        while True:
            msg = self._receive()
            self._check_commanding(msg)
            self._take(msg)
            if self._client.answer_due:
                return

    def close(self) -> None:
        """Stop commanding: close the socket (idempotent). The robot's own controller then holds the arm."""
        self._closed = True
        self._client.close()

    # --- RobotLink ---------------------------------------------------------------------------------
    def answer_late_s(self) -> float:
        """How late the last answer went out after its message arrived, s (module docstring)."""
        return self._late_s

    def link_status(self) -> dict[str, Any]:
        """The fields of controller.control.messages.RobotLinkStatus."""
        msg, stats = self._msg, self._client.stats
        return {
            "session_state": msg.session_state.name if msg else "none",
            "quality": msg.quality.name if msg else "none",
            "safety_state": msg.safety_state.name if msg and msg.safety_state is not None else "unknown",
            "send_period_ms": self._send_period_ms,
            "received": stats.received,
            "lost": stats.lost,
            "duplicates": stats.duplicates,
            "out_of_order": stats.stale,
            "refused": stats.foreign + stats.undecodable,
            "late_answers": self.late_answers,
            "answer_late_us": self._late_s * 1e6,
        }

    # --- the link ----------------------------------------------------------------------------------
    def _new_client(self, port: int) -> FriClient:
        try:
            return FriClient(port, **self._client_args)
        except ValueError as exc:
            raise BackendError(f"FRI client: {exc}") from exc

    def _receive(self, timeout_s: float | None = None) -> MonitoringMessage:
        try:
            msg = self._client.receive(timeout_s)
        except FriFault as exc:
            raise BackendError(f"FRI {exc.reason}: {exc}") from exc
        self._received_local = time.perf_counter()
        return msg

    def _connect(self) -> None:
        """Answer the robot until it commands (COMMANDING_ACTIVE with a GOOD quality), at most connect_timeout_s."""
        deadline = time.monotonic() + self._connect_timeout_s
        # the messages that queued while the session started (its log, its zones) are stale, and the socket's
        # buffer may have overflowed: a new socket on the same port starts from the robot's next message
        port = self._client.port
        self._client.close()
        self._client = self._new_client(port)
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                last = self._client.last
                seen = f"last session state {last.session_state.name}" if last else "no monitoring message arrived"
                raise BackendError(
                    f"FRI connect: the robot did not start commanding within {self._connect_timeout_s:g} s ({seen};"
                    f" the client listens on UDP port {self._client.port}: docs/robot.md, FRI)"
                )
            if self._stop is not None and self._stop.is_set():
                raise BackendError("FRI connect: stopped while waiting for the robot to start commanding")
            try:
                msg = self._client.receive(min(remaining, 0.1))
            except FriFault as exc:
                if exc.reason == "timeout":
                    continue  # nothing yet: a robot application is started by hand
                raise BackendError(f"FRI {exc.reason}: {exc}") from exc
            self._received_local = time.perf_counter()
            self._check_setup(msg)
            if msg.session_state == SessionState.COMMANDING_ACTIVE and msg.quality >= ConnectionQuality.GOOD:
                self._take(msg)
                return
            self._msg = msg
            try:
                self._client.answer(joint_torque_nm=np.zeros(N_JOINTS))  # position only, or zero extra torque
            except (FriFault, ValueError, OSError) as exc:
                raise BackendError(f"FRI answer: {exc}") from exc

    def _check_setup(self, msg: MonitoringMessage) -> None:
        """The robot application is set up as this session expects (docs/robot.md, FRI)."""
        wrong = []
        if msg.send_period_ms is not None and msg.send_period_ms != self._send_period_ms:
            wrong.append(f"send period {msg.send_period_ms} ms, expected {self._send_period_ms} ms")
        if msg.receive_multiplier is not None and msg.receive_multiplier != self._multiplier:
            wrong.append(f"receive multiplier {msg.receive_multiplier}, expected {self._multiplier}")
        if msg.session_state in (SessionState.COMMANDING_WAIT, SessionState.COMMANDING_ACTIVE):
            if msg.client_command_mode != ClientCommandMode.TORQUE:
                mode = msg.client_command_mode.name if msg.client_command_mode is not None else "none"
                wrong.append(f"client command mode {mode}, expected TORQUE")
            if msg.control_mode is not None and msg.control_mode != ControlMode.JOINT_IMPEDANCE:
                wrong.append(f"control mode {msg.control_mode.name}, expected JOINT_IMPEDANCE")
        if wrong:
            raise BackendError(f"FRI setup: the robot application runs with {'; '.join(wrong)} (docs/robot.md)")
        self._check_safety(msg)

    @staticmethod
    def _check_safety(msg: MonitoringMessage) -> None:
        if msg.safety_state is not None and msg.safety_state != SafetyState.NORMAL:
            raise BackendError(f"FRI safety_state: the robot reports {msg.safety_state.name} (a safety stop)")

    def _check_commanding(self, msg: MonitoringMessage) -> None:
        """The cause first: a safety stop, then the quality (either ends commanding on the robot), then the state."""
        self._check_safety(msg)
        if msg.quality < ConnectionQuality.GOOD:
            raise BackendError(f"FRI quality: the connection quality fell to {msg.quality.name} (below GOOD)")
        if msg.session_state != SessionState.COMMANDING_ACTIVE:
            raise BackendError(f"FRI session_state: the robot left COMMANDING_ACTIVE for {msg.session_state.name}")
        if msg.client_command_mode != ClientCommandMode.TORQUE:
            raise BackendError("FRI setup: the robot left torque command mode")

    def _take(self, msg: MonitoringMessage) -> None:
        """Make msg the message being answered: its time, positions, velocity estimate and torques."""
        robot_t = msg.timestamp_s
        if robot_t is None:  # no robot clock: count send periods
            robot_t = (self._state.t + self._dt) if self._state is not None else 0.0
        elif self._t0 is None:
            self._t0 = robot_t
        t = robot_t - (self._t0 or 0.0)
        q = np.array(msg.measured_q_rad, dtype=float)
        dq = self._velocity.update(t, q)
        self._msg = msg
        self._state = RobotState(t, q, dq, np.array(msg.measured_torque_nm, dtype=float))

    def _answer(self, tau: np.ndarray) -> None:
        try:
            sent = self._client.answer(joint_torque_nm=tau)
        except (FriFault, ValueError, OSError) as exc:
            raise BackendError(f"FRI answer: {exc}") from exc
        if sent is None:
            return
        self._late_s = max(0.0, time.perf_counter() - self._received_local)
        self.late_answers += self._late_s > 0.5 * self._dt
