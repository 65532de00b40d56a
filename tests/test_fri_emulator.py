"""The FRI emulator: its session-state policy, its faulty link, and whole emulated sessions over real UDP on
loopback (emulator in a thread, FriClient in the test) with every fault and its outcome; `cuffguard fri
emulate` and `cuffguard robot check` in subprocesses.

Sessions run at a 5 ms send period, so a loaded machine still answers on time; outcomes are asserted with
margins (states reached, faults raised, counts that must agree), never timings."""

from __future__ import annotations

import contextlib
import io
import json
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from controller.backends import MujocoBackend
from controller.backends.fri.client import FriClient
from controller.backends.fri.emulator import EmulatorReport, FriEmulator
from controller.backends.fri.emulator_faults import EmulatorFaults, FaultyLink
from controller.backends.fri.emulator_policy import (
    MIN_JUDGED,
    QUALITY_WINDOW,
    READY_CYCLES,
    WAIT_CYCLES,
    SessionPolicy,
    quality_of,
)
from controller.backends.fri.errors import FriFault
from controller.backends.fri.protocol import (
    CommandMessage,
    ConnectionQuality,
    DriveState,
    MonitoringMessage,
    SafetyState,
    SessionState,
    decode_command,
    encode_command,
    encode_monitoring,
)
from controller.robot.model import RobotModel

# emulated sessions over UDP at a 5 ms send period (answers on time, late, latencies): alone on the cores; the
# policy tests without a network take milliseconds
pytestmark = pytest.mark.exclusive_cpu

REPO = Path(__file__).resolve().parents[1]
PROFILE = json.loads((REPO / "profiles" / "demo" / "patient.json").read_text())
PERIOD_MS = 5
S = SessionState


# --- the policy, without a network -----------------------------------------------------------------------


def test_quality_thresholds() -> None:
    assert quality_of(1.0, MIN_JUDGED - 1) == ConnectionQuality.POOR
    assert quality_of(1.0, MIN_JUDGED) == ConnectionQuality.EXCELLENT
    assert quality_of(0.95, 100) == ConnectionQuality.GOOD
    assert quality_of(0.8, 100) == ConnectionQuality.FAIR
    assert quality_of(0.5, 100) == ConnectionQuality.POOR


def states_of(policy: SessionPolicy, answers: list[bool]) -> list[SessionState]:
    seen = [policy.state]
    for a in answers:
        if policy.record(a) != seen[-1]:
            seen.append(policy.state)
    return seen


def test_answers_on_time_lead_to_commanding_active() -> None:
    p = SessionPolicy()
    assert states_of(p, [True] * (MIN_JUDGED + READY_CYCLES + WAIT_CYCLES)) == [
        S.MONITORING_WAIT,
        S.MONITORING_READY,
        S.COMMANDING_WAIT,
        S.COMMANDING_ACTIVE,
    ]
    assert p.quality == ConnectionQuality.EXCELLENT


def test_missing_answers_end_commanding_for_good() -> None:
    p = SessionPolicy()
    states_of(p, [True] * 200)
    assert p.state == S.COMMANDING_ACTIVE
    seen = states_of(p, [False] * QUALITY_WINDOW)
    assert seen == [S.COMMANDING_ACTIVE, S.MONITORING_READY, S.MONITORING_WAIT]
    assert states_of(p, [True] * 300) == [S.MONITORING_WAIT, S.MONITORING_READY]  # no new motion by itself


def test_monitor_only_idle_safety_stop_and_forced_quality() -> None:
    p = SessionPolicy(monitor_only=True)
    assert states_of(p, [True] * 300)[-1] == S.MONITORING_READY
    p = SessionPolicy()
    states_of(p, [True] * 200)
    p.stop_commanding()
    assert p.state == S.MONITORING_READY
    assert states_of(p, [True] * 100)[-1] == S.MONITORING_READY
    p.idle()
    assert states_of(p, [True] * 100) == [S.IDLE]
    p = SessionPolicy()
    states_of(p, [True] * 200)
    p.force_quality(ConnectionQuality.POOR)
    assert p.record(True) == S.MONITORING_WAIT and p.quality == ConnectionQuality.POOR


# --- the link, with explicit times ---------------------------------------------------------------------


@pytest.fixture
def pair() -> tuple[socket.socket, socket.socket]:
    a, b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM), socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    a.bind(("127.0.0.1", 0))
    b.bind(("127.0.0.1", 0))
    b.settimeout(0.2)
    yield a, b
    a.close()
    b.close()


def received(sock: socket.socket, wait: bool = True) -> list[bytes]:
    out = []
    sock.settimeout(0.2 if wait else 0.0)
    while True:
        try:
            out.append(sock.recv(100))
        except (TimeoutError, BlockingIOError):
            return out


def through(pair: tuple[socket.socket, socket.socket], faults: EmulatorFaults, n: int = 200) -> list[bytes]:
    a, b = pair
    link = FaultyLink(a, b.getsockname(), faults)
    out = []
    for i in range(n):
        link.send(i.to_bytes(2, "big"), now=i * 0.001)
        link.flush(i * 0.001)
        out += received(b, wait=False)  # as it goes: the receive buffer holds a few hundred
    link.flush(1e9)
    return out + received(b)


def test_the_link_loses_duplicates_reorders_as_told(pair: tuple[socket.socket, socket.socket]) -> None:
    got = [int.from_bytes(d, "big") for d in through(pair, EmulatorFaults(loss_percent=20, seed=3))]
    assert 120 < len(got) < 190 and got == sorted(got)
    got = [int.from_bytes(d, "big") for d in through(pair, EmulatorFaults(duplicate_percent=100))]
    assert got == [i for i in range(200) for _ in (0, 1)]
    got = [int.from_bytes(d, "big") for d in through(pair, EmulatorFaults(reorder_percent=100))]
    assert got[:4] == [1, 0, 3, 2] and sorted(got) == list(range(200))


def test_the_link_delays_and_cuts(pair: tuple[socket.socket, socket.socket]) -> None:
    a, b = pair
    link = FaultyLink(a, b.getsockname(), EmulatorFaults(delay_ms=10, jitter_ms=5))
    link.send(b"x", now=0.0)
    link.flush(0.0099)
    assert received(b) == []
    due = link.next_due()
    assert due is not None and 0.010 <= due <= 0.015
    link.flush(0.016)
    assert received(b) == [b"x"]
    link.cut = True
    link.send(b"y", now=1.0)
    link.flush(2.0)
    assert received(b) == [] and link.counts.cut == 1


@pytest.mark.parametrize(
    "bad", [{"loss_percent": 101}, {"delay_ms": -1}, {"jitter_ms": float("nan")}, {"cut_at_s": float("inf")}]
)
def test_fault_values_are_validated(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        EmulatorFaults(**bad)  # type: ignore[arg-type]


# --- whole sessions over UDP ------------------------------------------------------------------------------


@dataclass
class ClientRun:
    fault: FriFault | None = None
    messages: list[MonitoringMessage] = field(default_factory=list)
    answers_after_idle: int = 0
    client: FriClient | None = None


def session(
    faults: EmulatorFaults | None = None,
    duration_s: float = 1.6,
    torque: np.ndarray | None = None,
    scenario: str = "passive",
) -> tuple[EmulatorReport, ClientRun]:
    """The emulator in a thread, a torque client here (answering with `torque`, zero by default)."""
    tau = np.zeros(7) if torque is None else torque
    client = FriClient(port=0, bind_host="127.0.0.1", timeout_s=0.3)
    backend = MujocoBackend.from_profile(PROFILE, scenario, 1000.0 / PERIOD_MS)
    emulator = FriEmulator(backend, ("127.0.0.1", client.port), PERIOD_MS, faults)
    out: dict[str, EmulatorReport] = {}
    thread = threading.Thread(target=lambda: out.setdefault("report", emulator.run(duration_s)))
    run = ClientRun(client=client)
    thread.start()
    try:
        while True:  # until the emulator has ended and its last datagrams are read
            try:
                msg = client.receive()
            except FriFault as exc:
                if exc.reason != "timeout" or thread.is_alive():
                    run.fault = exc
                break
            run.messages.append(msg)
            sent = client.answer(joint_torque_nm=tau)
            if msg.session_state == S.IDLE and sent is not None:
                run.answers_after_idle += 1
    finally:
        thread.join()
        emulator.close()
        client.close()
    return out["report"], run


def states(run: ClientRun) -> list[SessionState]:
    assert run.client is not None
    return run.client.stats.states


def test_a_clean_session_reaches_commanding_and_applies_the_torques() -> None:
    tau = np.array([2.0, 0, 0, 0, 0, 0, 0])
    report, run = session(torque=tau)
    assert run.fault is None
    seen = states(run)  # in this order (a loaded machine may add a fallback between them)
    ladder = [S.MONITORING_WAIT, S.MONITORING_READY, S.COMMANDING_WAIT, S.COMMANDING_ACTIVE]
    assert seen[0] == S.MONITORING_WAIT and all(s in seen for s in ladder)
    assert [seen.index(s) for s in ladder] == sorted(seen.index(s) for s in ladder)
    assert report.torques_applied > 50 and report.invalid == 0 and report.refused_torques == 0
    assert report.on_time + report.late + report.missing == report.messages  # every message judged once
    assert report.on_time > 0.5 * report.messages  # (late answers on a loaded machine are not a fault here)
    active = [m for m in run.messages if m.session_state == S.COMMANDING_ACTIVE][10:]
    last = active[-1]
    assert last.commanded_torque_nm is not None and np.array_equal(last.commanded_torque_nm, tau)
    gravity = RobotModel().gravity(last.measured_q_rad)
    assert np.allclose(last.measured_torque_nm - gravity, tau, atol=0.01)  # on top of gravity comp (of the step)
    assert report.states[0] == (0.0, "MONITORING_WAIT")


def test_torques_beyond_the_limits_are_refused_and_end_commanding() -> None:
    report, run = session(torque=np.array([500.0, 0, 0, 0, 0, 0, 0]))
    assert report.refused_torques > 0 and report.torques_applied == 0
    assert S.COMMANDING_ACTIVE in states(run) and states(run)[-1] != S.COMMANDING_ACTIVE


def test_loss_is_survived_and_counted_by_both_sides() -> None:
    report, run = session(EmulatorFaults(loss_percent=4, seed=1))
    assert run.fault is None and report.link.dropped > 5
    assert run.client is not None and run.client.stats.lost == report.link.dropped
    assert S.COMMANDING_ACTIVE in states(run)


def test_duplicates_are_dropped_and_counted() -> None:
    report, run = session(EmulatorFaults(duplicate_percent=10, seed=2))
    assert run.fault is None and report.link.duplicated > 10
    assert run.client is not None and run.client.stats.duplicates == report.link.duplicated
    assert S.COMMANDING_ACTIVE in states(run)


def test_reordering_is_survived_and_counted() -> None:
    report, run = session(EmulatorFaults(reorder_percent=5, seed=3))
    assert run.fault is None and report.link.reordered > 3
    assert run.client is not None and run.client.stats.stale == report.link.reordered
    assert S.COMMANDING_ACTIVE in states(run)


def test_delay_and_jitter_show_in_the_latency() -> None:
    report, run = session(EmulatorFaults(delay_ms=2, jitter_ms=1))
    assert run.fault is None and report.latency_median_ms is not None and report.latency_median_ms >= 2.0
    assert report.link.delayed == report.link.sent


def test_answers_later_than_the_period_keep_the_session_from_commanding() -> None:
    report, run = session(EmulatorFaults(delay_ms=2 * PERIOD_MS), duration_s=1.0)
    assert report.late > 0.5 * report.messages and report.on_time == 0
    assert report.final_quality == "POOR" and set(states(run)) == {S.MONITORING_WAIT}


def test_a_cut_link_is_a_client_timeout() -> None:
    report, run = session(EmulatorFaults(cut_at_s=1.0))
    assert run.fault is not None and run.fault.reason == "timeout"
    assert report.link.cut > 0 and report.final_state != "COMMANDING_ACTIVE"


def test_a_quality_drop_ends_commanding() -> None:
    report, run = session(EmulatorFaults(quality_drop_at_s=1.0))
    assert S.COMMANDING_ACTIVE in states(run) and states(run)[-1] == S.MONITORING_WAIT
    assert run.messages[-1].quality == ConnectionQuality.POOR and report.final_quality == "POOR"


def test_a_wrong_identifier_is_a_client_fault() -> None:
    _, run = session(EmulatorFaults(wrong_id_at_s=0.5), duration_s=1.0)
    assert run.fault is not None and run.fault.reason == "wrong_identifier"


def test_garbage_is_a_client_fault() -> None:
    _, run = session(EmulatorFaults(garbage_at_s=0.5), duration_s=1.0)
    assert run.fault is not None and run.fault.reason == "undecodable"


def test_a_robot_side_stop_goes_idle_and_is_not_answered() -> None:
    report, run = session(EmulatorFaults(idle_at_s=1.0))
    assert S.COMMANDING_ACTIVE in states(run) and states(run)[-1] == S.IDLE
    assert run.answers_after_idle == 0 and report.final_state == "IDLE"


def test_a_safety_stop_is_reported_and_ends_commanding() -> None:
    report, run = session(EmulatorFaults(safety_stop_at_s=1.0))
    last = run.messages[-1]
    assert last.safety_state == SafetyState.STOP_LEVEL_1 and last.drive_states == (DriveState.OFF,) * 7
    assert S.COMMANDING_ACTIVE in states(run)
    assert states(run)[-1] in (S.MONITORING_READY, S.MONITORING_WAIT)  # WAIT if late answers drop the quality
    assert report.final_state == states(run)[-1].name and report.torques_applied > 0


# --- the commands, in subprocesses ------------------------------------------------------------------------


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "app.cli", *args]


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def test_robot_check_against_the_emulator() -> None:
    port = free_port()
    check = subprocess.Popen(
        cli("robot", "check", "--fri-port", str(port), "--timeout", "60", "--watch", "1.5"),
        stdout=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    assert check.stdout is not None
    out = check.stdout.readline()  # listening: the emulator starts after the check, as at a robot
    assert "listening on UDP port" in out, out
    emulate = subprocess.run(
        cli("fri", "emulate", "--client", f"127.0.0.1:{port}", "--duration", "4", "--send-period-ms", "5", "--json"),
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )
    rest, _ = check.communicate(timeout=60)
    out += rest
    assert check.returncode == 0, out
    assert emulate.returncode == 0, emulate.stderr
    report = json.loads(emulate.stdout)
    assert "session state MONITORING_" in out and "send period 5 ms" in out and "joint positions (deg) [" in out
    assert report["answers"] > 50 and "MONITORING_READY" in [s for _, s in report["states"]]
    assert report["torques_applied"] == 0  # monitor only: never a torque


def test_robot_check_says_what_is_wrong_when_nothing_arrives(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robot", "check", "--fri-port", str(free_port()), "--timeout", "0.3"]) == 1
    out = capsys.readouterr().out
    assert "no FRI monitoring message on UDP port" in out and "firewall" in out


@pytest.mark.parametrize(
    "args", [["--client", "nohost", "--duration", "1"], ["--client", "127.0.0.1:1", "--duration", "1", "--loss", "200"]]
)
def test_fri_emulate_refuses_bad_input(args: list[str]) -> None:
    try:
        code = main(["fri", "emulate", *args])
    except SystemExit as exc:  # argparse's own refusal
        code = exc.code  # type: ignore[assignment]
    assert code == 2


def robot_check_with(message: Callable[[int], bytes], *args: str) -> tuple[int, str, list[bytes]]:
    """`cuffguard robot check` in this process, a scripted robot on 127.0.0.1 sending message(seq) for seq = 0, 1,
    ... every 5 ms (as a robot does, from before the check listens); the exit status, what it printed, and the
    answers the robot got."""
    port = free_port()
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.settimeout(0.005)
    answers: list[bytes] = []
    stop = threading.Event()

    def send() -> None:
        seq = 0
        while not stop.is_set():
            robot.sendto(message(seq), ("127.0.0.1", port))
            seq += 1
            try:
                answers.append(robot.recv(2048))
            except (TimeoutError, ConnectionRefusedError):
                pass

    out = io.StringIO()
    thread = threading.Thread(target=send)
    thread.start()
    try:
        with contextlib.redirect_stdout(out):
            code = main(["robot", "check", "--fri-port", str(port), "--timeout", "2", "--watch", "0.5", *args])
    finally:
        stop.set()
        thread.join()
        robot.close()
    return code, out.getvalue(), answers


def monitoring_bytes(seq: int, state: SessionState) -> bytes:
    q = np.zeros(7)
    return encode_monitoring(
        MonitoringMessage(
            sequence_counter=seq,
            reflected_sequence_counter=0,
            session_state=state,
            quality=ConnectionQuality.GOOD,
            measured_q_rad=q,
            measured_torque_nm=q,
            external_torque_nm=q,
            commanded_q_rad=q + 0.1,
            ipo_q_rad=q + 0.2,
        )
    )


CYCLE = [S.MONITORING_READY, S.COMMANDING_WAIT, S.COMMANDING_ACTIVE, S.IDLE, S.MONITORING_WAIT]


def test_robot_check_never_commands() -> None:
    code, out, answers = robot_check_with(lambda seq: monitoring_bytes(seq, CYCLE[seq % 5]))
    assert code == 0 and "the robot was COMMANDING" in out
    got = [decode_command(a) for a in answers]
    assert len(got) > 5
    assert {CYCLE[c.reflected_sequence_counter % 5] for c in got} <= {S.MONITORING_READY, S.MONITORING_WAIT}
    assert all(c.joint_torque_nm is None and c.wrench is None for c in got)
    assert all(np.allclose(c.joint_position_rad, 0.1) for c in got)  # the position the robot commanded


def test_robot_check_names_the_hosts_it_ignored() -> None:
    code, out, answers = robot_check_with(
        lambda seq: monitoring_bytes(seq, S.MONITORING_WAIT), "--robot-host", "127.0.0.2", "--timeout", "0.5"
    )
    assert code == 1 and answers == []
    assert "came from 127.0.0.1, not from --robot-host 127.0.0.2" in out


def test_robot_check_reports_a_wrong_identifier() -> None:
    q = np.zeros(7)
    wrong = encode_command(CommandMessage(sequence_counter=0, reflected_sequence_counter=0, joint_position_rad=q))
    code, out, _ = robot_check_with(lambda seq: wrong)
    assert code == 1 and "FAULT (wrong_identifier)" in out
