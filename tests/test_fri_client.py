"""FriClient over real UDP on loopback against a scripted robot side: the answer in every session state,
counters, receiveMultiplier, the source filter, and every fault with its reason."""

from __future__ import annotations

import dataclasses
import socket
import time
from collections.abc import Iterator

import numpy as np
import pytest

from controller.backends.fri.client import FriClient
from controller.backends.fri.errors import FriFault
from controller.backends.fri.protocol import (
    COMMAND_MESSAGE_ID,
    ClientCommandMode,
    CommandMessage,
    ConnectionQuality,
    MonitoringMessage,
    SessionState,
    decode_command,
    encode_command,
    encode_monitoring,
)

Q_MEASURED = np.linspace(-0.5, 0.5, 7)
Q_COMMANDED = Q_MEASURED + 0.001
Q_IPO = Q_MEASURED + 0.002


def monitoring(seq: int, state: SessionState = SessionState.MONITORING_READY, **kw: object) -> MonitoringMessage:
    fields: dict[str, object] = {
        "sequence_counter": seq,
        "reflected_sequence_counter": 0,
        "session_state": state,
        "quality": ConnectionQuality.GOOD,
        "measured_q_rad": Q_MEASURED,
        "measured_torque_nm": np.zeros(7),
        "external_torque_nm": np.zeros(7),
        "send_period_ms": 1,
        "receive_multiplier": 1,
        "client_command_mode": ClientCommandMode.TORQUE,
        "commanded_q_rad": Q_COMMANDED,
        "ipo_q_rad": Q_IPO,
    }
    fields.update(kw)
    return MonitoringMessage(**fields)  # type: ignore[arg-type]


class Robot:
    """The robot side of the test: a socket of its own, sending to the client's port."""

    def __init__(self, client_port: int, host: str = "127.0.0.1") -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, 0))
        self.sock.settimeout(0.5)
        self.client = ("127.0.0.1", client_port)

    def send(self, msg: MonitoringMessage | bytes) -> None:
        self.sock.sendto(msg if isinstance(msg, bytes) else encode_monitoring(msg), self.client)

    def answer(self) -> CommandMessage:
        data, _ = self.sock.recvfrom(2048)
        return decode_command(data)

    def no_answer(self) -> bool:
        self.sock.settimeout(0.05)
        try:
            self.sock.recvfrom(2048)
        except TimeoutError:
            return True
        finally:
            self.sock.settimeout(0.5)
        return False


@pytest.fixture
def client() -> Iterator[FriClient]:
    c = FriClient(port=0, bind_host="127.0.0.1", timeout_s=0.5)
    yield c
    c.close()


@pytest.fixture
def robot(client: FriClient) -> Iterator[Robot]:
    r = Robot(client.port)
    yield r
    r.sock.close()


def test_monitoring_states_are_answered_with_the_commanded_position_and_counters(
    client: FriClient, robot: Robot
) -> None:
    for seq, state in enumerate([SessionState.MONITORING_WAIT, SessionState.MONITORING_READY] * 2, start=10):
        robot.send(monitoring(seq, state))
        assert client.receive().sequence_counter == seq
        sent = client.answer(joint_torque_nm=np.ones(7))  # a torque in a monitoring state is not sent
        got = robot.answer()
        assert sent is not None and got.sequence_counter == seq - 10 and got.reflected_sequence_counter == seq
        assert np.array_equal(got.joint_position_rad, Q_COMMANDED) and got.joint_torque_nm is None
    assert client.stats.answers == 4 and client.stats.received == 4


def test_a_second_answer_to_the_same_message_is_not_sent(client: FriClient, robot: Robot) -> None:
    robot.send(monitoring(1))
    client.receive()
    assert client.answer() is not None and client.answer() is None
    robot.answer()
    assert robot.no_answer()


@pytest.mark.parametrize("state", [SessionState.COMMANDING_WAIT, SessionState.COMMANDING_ACTIVE])
def test_commanding_states_send_the_ipo_position_and_the_torque(
    client: FriClient, robot: Robot, state: SessionState
) -> None:
    robot.send(monitoring(5, state))
    client.receive()
    tau = np.linspace(-1, 1, 7)
    client.answer(joint_torque_nm=tau)
    got = robot.answer()
    assert np.array_equal(got.joint_position_rad, Q_IPO)
    assert got.joint_torque_nm is not None and np.array_equal(got.joint_torque_nm, tau)
    assert got.wrench is None


def test_wrench_mode_sends_the_wrench(client: FriClient, robot: Robot) -> None:
    robot.send(monitoring(5, SessionState.COMMANDING_ACTIVE, client_command_mode=ClientCommandMode.WRENCH))
    client.receive()
    client.answer(wrench=[1, 2, 3, 0.1, 0.2, 0.3])
    got = robot.answer()
    assert got.wrench is not None and np.array_equal(got.wrench, [1, 2, 3, 0.1, 0.2, 0.3])
    assert got.joint_torque_nm is None and np.array_equal(got.joint_position_rad, Q_IPO)


def test_commanding_without_the_modes_command_or_with_a_bad_one_is_refused(client: FriClient, robot: Robot) -> None:
    robot.send(monitoring(5, SessionState.COMMANDING_ACTIVE))
    client.receive()
    with pytest.raises(ValueError, match="torque mode"):
        client.answer()
    with pytest.raises(ValueError, match="finite"):
        client.answer(joint_torque_nm=[0, 0, 0, 0, 0, 0, float("nan")])
    assert robot.no_answer() and client.stats.answers == 0


def test_commanding_without_an_ipo_position_is_a_fault(client: FriClient, robot: Robot) -> None:
    robot.send(monitoring(5, SessionState.COMMANDING_ACTIVE, ipo_q_rad=None))
    client.receive()
    with pytest.raises(FriFault) as info:
        client.answer(joint_torque_nm=np.zeros(7))
    assert info.value.reason == "undecodable"


def test_idle_is_not_answered(client: FriClient, robot: Robot) -> None:
    robot.send(monitoring(1, SessionState.IDLE))
    assert client.receive().session_state == SessionState.IDLE
    assert not client.answer_due and client.answer(joint_torque_nm=np.zeros(7)) is None
    assert robot.no_answer()


def test_every_receive_multiplier_th_message_is_answered(client: FriClient, robot: Robot) -> None:
    answered = []
    for seq in range(1, 7):
        robot.send(monitoring(seq, receive_multiplier=3))
        client.receive()
        if client.answer() is not None:
            answered.append(robot.answer().reflected_sequence_counter)
    assert answered == [3, 6]


def test_session_state_changes_are_reported(robot: Robot, client: FriClient) -> None:
    seen: list[tuple[SessionState | None, SessionState]] = []
    c = FriClient(port=0, bind_host="127.0.0.1", timeout_s=0.5, on_state=lambda a, b: seen.append((a, b)))
    r = Robot(c.port)
    states = [SessionState.MONITORING_WAIT, SessionState.MONITORING_WAIT, SessionState.MONITORING_READY]
    for seq, state in enumerate(states):
        r.send(monitoring(seq, state))
        c.receive()
    assert seen == [(None, SessionState.MONITORING_WAIT), (SessionState.MONITORING_WAIT, SessionState.MONITORING_READY)]
    assert c.stats.states == [SessionState.MONITORING_WAIT, SessionState.MONITORING_READY]
    c.close()
    r.sock.close()


def test_silence_is_a_timeout_fault_not_a_hang(client: FriClient) -> None:
    t0 = time.monotonic()
    with pytest.raises(FriFault) as info:
        client.receive(timeout_s=0.05)
    assert info.value.reason == "timeout" and "50.0 ms" in str(info.value)
    assert time.monotonic() - t0 < 5.0  # bounded (generous: the machine is shared)


def test_a_wrong_identifier_is_a_fault(client: FriClient, robot: Robot) -> None:
    cmd = CommandMessage(sequence_counter=0, reflected_sequence_counter=0, joint_position_rad=np.zeros(7))
    robot.send(encode_command(cmd))
    with pytest.raises(FriFault) as info:
        client.receive()
    assert info.value.reason == "wrong_identifier" and f"{COMMAND_MESSAGE_ID:#x}" in str(info.value)


def test_garbage_is_a_fault(client: FriClient, robot: Robot) -> None:
    robot.send(monitoring(1))
    client.receive()
    robot.send(b"\xde\xad\xbe\xef" * 10)
    with pytest.raises(FriFault) as info:
        client.receive()
    assert info.value.reason == "undecodable" and client.stats.undecodable == 1


def test_a_tolerance_for_undecodable_datagrams_is_configurable(robot: Robot) -> None:
    c = FriClient(port=0, bind_host="127.0.0.1", timeout_s=0.5, max_undecodable=1)
    r = Robot(c.port)
    r.send(b"\xff")
    r.send(monitoring(1))
    assert c.receive().sequence_counter == 1 and c.stats.undecodable == 1
    c.close()
    r.sock.close()


def test_single_losses_and_duplicates_are_survived_and_counted(client: FriClient, robot: Robot) -> None:
    for seq in (1, 2, 2, 4, 5, 5, 5, 6):
        robot.send(monitoring(seq))
    got = [client.receive().sequence_counter for _ in range(5)]
    assert got == [1, 2, 4, 5, 6]
    assert client.stats.lost == 1 and client.stats.duplicates == 3 and client.stats.received == 5


def test_a_reordered_datagram_is_dropped_and_counted(client: FriClient, robot: Robot) -> None:
    for seq in (1, 3, 2, 4):
        robot.send(monitoring(seq))
    assert [client.receive().sequence_counter for _ in range(3)] == [1, 3, 4]
    assert client.stats.stale == 1 and client.stats.lost == 1


def test_stale_datagrams_beyond_the_tolerance_are_a_fault(client: FriClient, robot: Robot) -> None:
    for seq in (10, 7, 8, 9):
        robot.send(monitoring(seq))
    client.receive()
    with pytest.raises(FriFault) as info:
        client.receive()
    assert info.value.reason == "out_of_order"


def test_a_long_gap_is_a_fault(client: FriClient, robot: Robot) -> None:
    robot.send(monitoring(1))
    robot.send(monitoring(5))
    client.receive()
    with pytest.raises(FriFault) as info:
        client.receive()
    assert info.value.reason == "lost" and "3 FRI messages missing" in str(info.value)


def test_sequence_counters_wrap(client: FriClient, robot: Robot) -> None:
    for seq in (2**32 - 2, 2**32 - 1, 0, 1):
        robot.send(monitoring(seq))
    assert [client.receive().sequence_counter for _ in range(4)] == [2**32 - 2, 2**32 - 1, 0, 1]
    assert client.stats.lost == 0 and client.stats.stale == 0


def test_the_client_counter_starts_at_zero_and_counts_answers(client: FriClient, robot: Robot) -> None:
    counters = []
    for seq in range(100, 104):
        robot.send(monitoring(seq))
        client.receive()
        client.answer()
        counters.append(robot.answer().sequence_counter)
    assert counters == [0, 1, 2, 3]


def test_with_a_robot_host_other_senders_are_ignored() -> None:
    c = FriClient(port=0, robot_host="127.0.0.2", timeout_s=0.2)
    stranger, robot = Robot(c.port, "127.0.0.1"), Robot(c.port, "127.0.0.2")
    stranger.send(monitoring(1))
    with pytest.raises(FriFault) as info:
        c.receive()
    assert info.value.reason == "timeout" and c.stats.foreign == 1
    robot.send(monitoring(2))
    assert c.receive().sequence_counter == 2 and c.peer is not None and c.peer[0] == "127.0.0.2"
    c.answer()
    assert robot.answer().reflected_sequence_counter == 2
    for s in (c, stranger.sock, robot.sock):
        s.close()


def test_answers_go_to_the_last_sender(client: FriClient, robot: Robot) -> None:
    other = Robot(client.port)
    robot.send(monitoring(1))
    client.receive()
    other.send(monitoring(2))
    client.receive()
    client.answer()
    assert other.answer().reflected_sequence_counter == 2 and robot.no_answer()
    other.sock.close()


def test_closed_client_and_bad_arguments(client: FriClient) -> None:
    client.close()
    client.close()
    with pytest.raises(FriFault) as info:
        client.receive()
    assert info.value.reason == "closed"
    for kwargs in ({"port": 70000}, {"timeout_s": 0.0}, {"timeout_s": float("nan")}, {"max_lost": -1}):
        with pytest.raises(ValueError):
            FriClient(**kwargs)  # type: ignore[arg-type]


def test_a_busy_port_is_an_os_error(client: FriClient) -> None:
    with pytest.raises(OSError):
        FriClient(port=client.port, bind_host="127.0.0.1")


def test_decoded_message_is_the_one_sent(client: FriClient, robot: Robot) -> None:
    msg = monitoring(42, SessionState.COMMANDING_ACTIVE, timestamp_s=17.5)
    robot.send(msg)
    got = client.receive()
    assert dataclasses.replace(got, measured_q_rad=msg.measured_q_rad).timestamp_s == 17.5
    assert np.array_equal(got.ipo_q_rad, Q_IPO) and client.session_state == SessionState.COMMANDING_ACTIVE
