"""FriBackend against a scripted robot over real UDP on loopback (one process; whole sessions against the emulator
are in tests/test_fri_session.py): the connection up to COMMANDING_ACTIVE, the answers, every fault it raises
with its reason, the velocity estimate and the link's status."""

from __future__ import annotations

import contextlib
import math
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from controller.backends import Backend, RobotLink
from controller.backends.fri.backend import FriBackend
from controller.backends.fri.protocol import (
    ClientCommandMode,
    ConnectionQuality,
    ControlMode,
    MonitoringMessage,
    SafetyState,
    SessionState,
    decode_command,
    encode_monitoring,
)
from controller.backends.fri.velocity import JointVelocityEstimate
from controller.errors import BackendError

S = SessionState
Q0 = np.array([0.1, 0.5, -0.2, -1.2, 0.3, 0.8, 0.0])


class Robot:
    """The robot side, scripted: sends monitoring messages to the backend's port, reads its answers."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(1.0)
        self.port = port
        self.seq = 0

    def send(self, state: SessionState = S.COMMANDING_ACTIVE, **fields: Any) -> int:
        t = fields.pop("t", None)  # the robot clock at sending, s; default: now (this process's clock)
        values: dict[str, Any] = {
            "sequence_counter": self.seq,
            "reflected_sequence_counter": 0,
            "session_state": state,
            "quality": ConnectionQuality.EXCELLENT,
            "measured_q_rad": Q0,
            "measured_torque_nm": np.full(7, 0.5),
            "external_torque_nm": np.zeros(7),
            "send_period_ms": 2,
            "receive_multiplier": 1,
            "safety_state": SafetyState.NORMAL,
            "control_mode": ControlMode.JOINT_IMPEDANCE,
            "client_command_mode": ClientCommandMode.TORQUE,
            "commanded_q_rad": Q0,
            "ipo_q_rad": Q0 + 0.01,
            "timestamp_s": 1000.0 + (time.perf_counter() if t is None else t),
        }
        values.update(fields)
        self.sock.sendto(encode_monitoring(MonitoringMessage(**values)), ("127.0.0.1", self.port))
        self.seq += 1
        return self.seq - 1

    def answer(self) -> Any:
        return decode_command(self.sock.recv(2048))

    def start(self, states: tuple[SessionState, ...], **fields: Any) -> threading.Thread:
        """In the background, as a robot does: the first state every 2 ms until the client answers (it listens
        from its first read_state), then the others, one per answer; `answers` collects the answers."""
        self.answers: list[Any] = []

        def run() -> None:
            self.sock.settimeout(0.002)
            for _ in range(2500):
                self.send(states[0], **fields)
                try:
                    self.answers.append(self.answer())
                    break
                except TimeoutError:
                    self.seq = 0  # the client had not started: no message was lost for it
            self.sock.settimeout(1.0)
            for i, state in enumerate(states[1:]):
                self.send(state, **fields)
                if i < len(states) - 2:
                    self.answers.append(self.answer())

        def guarded() -> None:
            with contextlib.suppress(OSError):  # the test closed the socket: a refused robot stops here
                run()

        thread = threading.Thread(target=guarded, daemon=True)
        thread.start()
        return thread

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def link() -> Iterator[tuple[FriBackend, Robot]]:
    backend = FriBackend(0, send_period_ms=2, timeout_s=0.05, connect_timeout_s=2.0)
    robot = Robot(backend.port)
    yield backend, robot
    backend.close()
    robot.close()


CONNECT = (S.MONITORING_WAIT, S.MONITORING_READY, S.COMMANDING_WAIT, S.COMMANDING_ACTIVE)


def connect(backend: FriBackend, robot: Robot, **fields: Any) -> list[Any]:
    """Up to COMMANDING_ACTIVE; the answers to the three states before it."""
    thread = robot.start(CONNECT, **fields)
    backend.read_state()
    thread.join(5.0)
    assert len(robot.answers) == 3
    return robot.answers


def test_it_is_a_backend_and_a_robot_link(link: tuple[FriBackend, Robot]) -> None:
    backend, _ = link
    assert isinstance(backend, Backend) and isinstance(backend, RobotLink)
    assert backend.dt == pytest.approx(0.002)


def test_it_answers_each_state_as_fri_requires_until_commanding(link: tuple[FriBackend, Robot]) -> None:
    backend, robot = link
    answers = connect(backend, robot)
    state = backend.read_state()
    np.testing.assert_allclose(state.q, Q0)
    np.testing.assert_allclose(state.tau_measured, 0.5)
    assert state.t == 0.0 and not state.dq.any()
    assert [a.reflected_sequence_counter for a in answers] == [0, 1, 2]
    assert [a.sequence_counter for a in answers] == [0, 1, 2]
    assert answers[0].joint_torque_nm is None and answers[1].joint_torque_nm is None  # monitoring: position only
    np.testing.assert_allclose(answers[0].joint_position_rad, Q0)
    np.testing.assert_allclose(answers[2].joint_torque_nm, 0.0)  # COMMANDING_WAIT: zero extra torque
    np.testing.assert_allclose(answers[2].joint_position_rad, Q0 + 0.01)  # the robot's interpolated position
    backend.send_command(np.arange(7.0))
    cmd = robot.answer()
    assert cmd.reflected_sequence_counter == 3
    np.testing.assert_allclose(cmd.joint_torque_nm, np.arange(7.0))
    assert backend.link_status()["session_state"] == "COMMANDING_ACTIVE"


def test_step_waits_for_the_next_message_and_estimates_the_velocity(link: tuple[FriBackend, Robot]) -> None:
    backend, robot = link
    connect(backend, robot, t=0.0)
    speed = np.linspace(-0.5, 0.5, 7)  # rad/s
    for k in range(1, 200):
        backend.send_command(np.zeros(7))
        robot.answer()
        robot.send(measured_q_rad=Q0 + speed * 0.002 * k, t=0.002 * k)
        backend.step()
    state = backend.read_state()
    assert state.t == pytest.approx(199 * 0.002)
    np.testing.assert_allclose(state.dq, speed, atol=1e-6)  # a constant speed, after 0.4 s of a 40 Hz filter


def test_a_single_lost_message_is_survived_and_counted(link: tuple[FriBackend, Robot]) -> None:
    backend, robot = link
    connect(backend, robot)
    backend.send_command(np.zeros(7))
    robot.seq += 1  # one message lost on the way
    robot.send()
    backend.step()
    assert backend.link_status()["lost"] == 1


@pytest.mark.parametrize(
    ("fields", "reason"),
    [
        ({"quality": ConnectionQuality.FAIR}, "FRI quality: .* FAIR"),
        ({"state": S.MONITORING_READY}, "FRI session_state: .* MONITORING_READY"),
        ({"state": S.IDLE}, "FRI session_state: .* IDLE"),
        ({"safety_state": SafetyState.STOP_LEVEL_1}, "FRI safety_state: .* STOP_LEVEL_1"),
        ({"client_command_mode": ClientCommandMode.POSITION}, "FRI setup: .* torque command mode"),
    ],
)
def test_a_fault_while_commanding_raises_with_its_reason(
    link: tuple[FriBackend, Robot], fields: dict[str, Any], reason: str
) -> None:
    backend, robot = link
    connect(backend, robot)
    backend.send_command(np.zeros(7))
    robot.send(fields.pop("state", S.COMMANDING_ACTIVE), **fields)
    with pytest.raises(BackendError, match=reason):
        backend.step()


def test_silence_garbage_and_a_wrong_identifier_raise_with_their_reason(link: tuple[FriBackend, Robot]) -> None:
    backend, robot = link
    connect(backend, robot)
    backend.send_command(np.zeros(7))
    with pytest.raises(BackendError, match="FRI timeout"):
        backend.step()
    robot.sock.sendto(b"\xff\x01garbage", ("127.0.0.1", robot.port))
    with pytest.raises(BackendError, match="FRI undecodable"):
        backend.step()


@pytest.mark.parametrize(
    ("fields", "reason"),
    [
        ({"send_period_ms": 1}, "send period 1 ms, expected 2 ms"),
        ({"receive_multiplier": 2}, "receive multiplier 2, expected 1"),
        ({"control_mode": ControlMode.POSITION}, "control mode POSITION, expected JOINT_IMPEDANCE"),
        ({"client_command_mode": ClientCommandMode.WRENCH}, "client command mode WRENCH, expected TORQUE"),
    ],
)
def test_a_robot_set_up_otherwise_is_refused_before_commanding(
    link: tuple[FriBackend, Robot], fields: dict[str, Any], reason: str
) -> None:
    backend, robot = link
    robot.start((S.COMMANDING_WAIT,), **fields)
    with pytest.raises(BackendError, match=reason):
        backend.read_state()


def test_a_robot_that_never_commands_ends_the_wait_with_what_it_saw() -> None:
    backend = FriBackend(0, timeout_s=0.05, connect_timeout_s=0.3)
    robot = Robot(backend.port)
    try:
        robot.start((S.MONITORING_READY,))
        with pytest.raises(BackendError, match=r"within 0.3 s .*last session state MONITORING_READY"):
            backend.read_state()
    finally:
        backend.close()
        robot.close()


def test_a_stop_ends_the_wait_for_the_robot() -> None:
    stop = threading.Event()
    backend = FriBackend(0, timeout_s=0.05, connect_timeout_s=30.0, stop=stop)
    threading.Timer(0.2, stop.set).start()
    t0 = time.monotonic()
    try:
        with pytest.raises(BackendError, match="stopped while waiting"):
            backend.read_state()
    finally:
        backend.close()
    assert time.monotonic() - t0 < 5.0


def test_bad_commands_are_refused_and_nothing_is_sent(link: tuple[FriBackend, Robot]) -> None:
    backend, robot = link
    connect(backend, robot)
    for bad in ([math.nan] * 7, [0.0] * 6, [0, 0, 0, 0, 0, 0, 1e4]):
        with pytest.raises(BackendError, match="tau_cmd"):
            backend.send_command(bad)
    robot.sock.settimeout(0.05)
    with pytest.raises(TimeoutError):
        robot.answer()
    backend.close()
    with pytest.raises(BackendError, match="closed"):
        backend.send_command(np.zeros(7))


@pytest.mark.exclusive_cpu  # "answered at once" is within 1 ms of wall time: a busy neighbour's time slice is longer
def test_lateness_is_the_time_from_the_message_to_its_answer(link: tuple[FriBackend, Robot]) -> None:
    backend, robot = link
    connect(backend, robot)
    backend.send_command(np.zeros(7))
    assert backend.answer_late_s() < 0.001  # answered at once
    robot.answer()
    robot.send()
    backend.step()
    time.sleep(0.005)  # a tick that took 5 ms
    backend.send_command(np.zeros(7))
    assert backend.answer_late_s() >= 0.005
    assert backend.link_status()["late_answers"] == 1 and backend.link_status()["answer_late_us"] >= 5000


def test_the_velocity_filter_keeps_its_estimate_on_a_repeated_time() -> None:
    est = JointVelocityEstimate(cutoff_hz=40.0, n=2)
    est.update(0.0, np.zeros(2))
    first = est.update(0.002, np.array([0.002, -0.002]))
    np.testing.assert_allclose(first, np.array([1.0, -1.0]) * (1 - math.exp(-2 * math.pi * 40 * 0.002)))
    np.testing.assert_allclose(est.update(0.002, np.array([5.0, 5.0])), first)
    with pytest.raises(BackendError, match="cutoff_hz"):
        JointVelocityEstimate(cutoff_hz=0.0)
