"""FriEmulator: the robot side of FRI over real UDP, backed by the MuJoCo stand-in (robot and simulated patient).

Every send period, in real time: a monitoring message from the simulation's state (measured positions and
torques; external torques from the brace's force on the robot; the set points equal to the measured
position, as joint impedance control at zero stiffness would keep them) goes from the emulator's own port to
the client's address; answers are read until the next message is due; the policy (emulator_policy) judges
the answer and steps the session state; in COMMANDING_ACTIVE the answer's joint torques are applied to the
simulation on top of its gravity compensation (MujocoBackend.send_command); the simulation advances one
period. Torques arriving in other states are checked but not applied (zero torque: gravity compensation
only). The faults of emulator_faults act on the way. run() returns an EmulatorReport. docs/robot.md,
"The FRI emulator".
"""

from __future__ import annotations

import math
import os
import select
import socket
import statistics
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from controller.backends.fri import _wire as w
from controller.backends.fri.emulator_faults import EmulatorFaults, FaultyLink, LinkCounts
from controller.backends.fri.emulator_policy import MAX_PERIOD_MS, MIN_PERIOD_MS, SessionPolicy
from controller.backends.fri.errors import FriDecodeError
from controller.backends.fri.protocol import (
    COMMAND_MESSAGE_ID,
    COMMANDING_STATES,
    MAX_DATAGRAM_BYTES,
    ClientCommandMode,
    CommandMessage,
    ConnectionQuality,
    ControlMode,
    DriveState,
    MonitoringMessage,
    OperationMode,
    SafetyState,
    SessionState,
    decode_command,
    encode_monitoring,
)
from controller.backends.mujoco_backend import MujocoBackend
from controller.errors import BackendError

POSITION_TOLERANCE_RAD = 1e-6  # an answer's joint position must be the one the protocol asks for


@dataclass
class EmulatorReport:
    """What the emulator saw. Answers: on_time (before the next message was due, correct), late (after),
    missing (never), invalid (undecodable, or not the answer the protocol asks for: position, torque),
    refused_torques (beyond the joint limits: not applied); latency of answers in ms; states: (t_s, name)
    for every state entered; link: the faulty link's counts."""

    duration_s: float
    send_period_ms: int
    messages: int = 0
    answers: int = 0
    on_time: int = 0
    late: int = 0
    missing: int = 0
    invalid: int = 0
    foreign: int = 0
    refused_torques: int = 0
    torques_applied: int = 0
    latency_median_ms: float | None = None
    latency_p99_ms: float | None = None
    overruns: int = 0
    states: list[tuple[float, str]] = field(default_factory=list)
    final_state: str = ""
    final_quality: str = ""
    faults: str = "none"
    link: LinkCounts = field(default_factory=LinkCounts)
    interrupted: bool = False

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return asdict(self)

    def lines(self) -> list[str]:
        """The report in words."""
        per = f"{1e4 * (self.late + self.missing) / self.messages:.1f}" if self.messages else "-"
        lat = (
            f"latency median {self.latency_median_ms:.3f} ms, p99 {self.latency_p99_ms:.3f} ms"
            if self.latency_median_ms is not None
            else "no latency (no answer)"
        )
        return [
            f"FRI emulator: {self.duration_s:.2f} s at {self.send_period_ms} ms, faults: {self.faults}"
            + (" (interrupted)" if self.interrupted else ""),
            f"  monitoring messages sent {self.messages} (on the wire {self.link.sent}; dropped {self.link.dropped},"
            f" duplicated {self.link.duplicated}, reordered {self.link.reordered}, cut {self.link.cut})",
            f"  answers received {self.answers}: on time {self.on_time}, late {self.late}, missing {self.missing},"
            f" invalid {self.invalid}, from other hosts {self.foreign} ({per} late or missing per 10,000 messages)",
            f"  {lat}; torques applied {self.torques_applied}, refused {self.refused_torques};"
            f" period overruns {self.overruns}",
            "  states: " + ", ".join(f"{name} at {t:.3f} s" for t, name in self.states),
            f"  final: {self.final_state}, quality {self.final_quality}",
        ]


def _with_identifier(data: bytes, identifier: int) -> bytes:
    """The same monitoring message with another messageIdentifier (the wrong-identifier fault)."""
    fields = w.scan(data, 0, len(data), "emulator")
    number, _, a, b = fields[0]
    assert number == 1  # encode_monitoring writes the header first
    header = w.Fields(data, a, b, "header")
    new = (
        w.write_varint_field(1, identifier)
        + w.write_varint_field(2, header.varints[2])
        + w.write_varint_field(3, header.varints[3])
    )
    return w.write_len(1, new) + data[b:]


class FriEmulator:
    """The robot side. backend: the stand-in (its rate must be 1000 / send_period_ms); client: (host, port)
    of the FRI client; bind_host: the emulator's own address (its port is any free one); monitor_only: the
    robot application never starts commanding. ValueError on bad arguments."""

    def __init__(
        self,
        backend: MujocoBackend,
        client: tuple[str, int],
        send_period_ms: int,
        faults: EmulatorFaults | None = None,
        *,
        bind_host: str = "127.0.0.1",
        monitor_only: bool = False,
    ) -> None:
        if not (isinstance(send_period_ms, int) and MIN_PERIOD_MS <= send_period_ms <= MAX_PERIOD_MS):
            raise ValueError(f"send_period_ms must be {MIN_PERIOD_MS}..{MAX_PERIOD_MS}, got {send_period_ms!r}")
        if not math.isclose(backend.dt, send_period_ms * 1e-3, rel_tol=1e-9):
            raise ValueError(f"the backend steps {backend.dt * 1e3:g} ms, the send period is {send_period_ms} ms")
        self._backend = backend
        self._period_ms = send_period_ms
        self._faults = faults or EmulatorFaults()
        self._client_ip = socket.gethostbyname(client[0])
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((bind_host, 0))
        self._sock.setblocking(False)
        self._link = FaultyLink(self._sock, (self._client_ip, client[1]), self._faults)
        self._policy = SessionPolicy(monitor_only)
        self._rng = np.random.default_rng(self._faults.seed)
        self._safety = SafetyState.NORMAL
        self._reflected = 0
        self._tau = np.zeros(7)
        self._judged: dict[int, str] = {}  # sequence -> on_time | invalid | missing | late

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) the emulator sends from."""
        host, port = self._sock.getsockname()[:2]
        return host, port

    def _monitoring(self, seq: int) -> MonitoringMessage:
        b = self._backend
        state = b.read_state()
        force_on_arm = b.truth()["coupling_force_N"]  # the brace's force on the patient's arm, {base}
        external = b.robot.arm_jacobian(state.q)[:3].T @ (-force_on_arm)  # (7,) Nm: the arm's force on the robot
        drives = DriveState.OFF if self._safety != SafetyState.NORMAL else DriveState.ACTIVE
        return MonitoringMessage(
            sequence_counter=seq,
            reflected_sequence_counter=self._reflected,
            session_state=self._policy.state,
            quality=self._policy.quality,
            measured_q_rad=state.q,
            measured_torque_nm=state.tau_measured,
            external_torque_nm=external,
            send_period_ms=self._period_ms,
            receive_multiplier=1,
            safety_state=self._safety,
            operation_mode=OperationMode.T1,
            drive_states=(drives,) * 7,
            control_mode=ControlMode.JOINT_IMPEDANCE,
            client_command_mode=ClientCommandMode.TORQUE,
            commanded_q_rad=state.q,
            commanded_torque_nm=self._tau,
            ipo_q_rad=state.q,
            timestamp_s=time.time(),
        )

    def _timed_faults(self, t: float, done: set[str]) -> str | None:
        """Apply the faults due at t (s); returns 'wrong_id' or 'garbage' when this message is to be replaced."""
        f = self._faults

        def due(name: str, at: float | None) -> bool:
            if at is None or t < at or name in done:
                return False
            done.add(name)
            return True

        if due("cut", f.cut_at_s):
            self._link.cut = True
        if due("quality", f.quality_drop_at_s):
            self._policy.force_quality(ConnectionQuality.POOR)
        if due("idle", f.idle_at_s):
            self._policy.idle()
        if due("safety", f.safety_stop_at_s):
            self._safety = SafetyState.STOP_LEVEL_1
            self._policy.stop_commanding()
        if due("wrong_id", f.wrong_id_at_s):
            return "wrong_id"
        if due("garbage", f.garbage_at_s):
            return "garbage"
        return None

    def run(self, duration_s: float) -> EmulatorReport:
        """Emulate for duration_s seconds of real time (>= one period); the report of what was seen (also after
        Ctrl-C: `interrupted`)."""
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s!r}")
        period = self._period_ms * 1e-3
        n = max(1, round(duration_s / period))
        report = EmulatorReport(duration_s=n * period, send_period_ms=self._period_ms, faults=self._faults.describe())
        latencies: list[float] = []
        sent_at: dict[int, float] = {}
        done: set[str] = set()
        t0 = time.perf_counter()
        msg, data = self._prepare(0, 0.0, done, report)
        previous = msg
        try:
            for k in range(n):
                t_k = k * period
                self._await(k - 1, previous, t0 + t_k, sent_at, latencies, report)  # until message k is due
                now = time.perf_counter()
                if now > t0 + t_k + 0.5 * period:  # behind (the machine was busy): the schedule restarts from now
                    t0 = now - t_k
                    report.overruns += 1
                self._link.send(data, now)
                self._link.flush(now)
                sent_at[k] = now
                report.messages += 1
                answered = self._await(k, msg, t0 + t_k + period, sent_at, latencies, report, until_judged=True)
                self._policy.record(answered)
                if k not in self._judged:
                    self._judged[k] = "missing"
                    report.missing += 1
                self._step()  # as soon as the answer is in: the next message is ready when due
                sent_at.pop(k - 50, None)  # keep the last 50 for late answers
                self._judged.pop(k - 50, None)
                previous = msg
                if k + 1 < n:
                    msg, data = self._prepare(k + 1, (k + 1) * period, done, report)
        except KeyboardInterrupt:  # Ctrl-C: the report of what ran
            report.interrupted = True
            report.duration_s = report.messages * period
        self._drain(sent_at, latencies, report, time.perf_counter() + 2 * period)
        if latencies:
            report.latency_median_ms = 1e3 * statistics.median(latencies)
            report.latency_p99_ms = 1e3 * float(np.percentile(latencies, 99))
        report.final_state = self._policy.state.name
        report.final_quality = self._policy.quality.name
        report.link = self._link.counts
        return report

    def _prepare(self, k: int, t_k: float, done: set[str], report: EmulatorReport) -> tuple[MonitoringMessage, bytes]:
        """Message k (due at t_k s) and its datagram, the faults due by then applied."""
        replace = self._timed_faults(t_k, done)
        msg = self._monitoring(k)
        if not report.states or report.states[-1][1] != msg.session_state.name:
            report.states.append((round(t_k, 6), msg.session_state.name))
        data = encode_monitoring(msg)
        if replace == "wrong_id":
            data = _with_identifier(data, COMMAND_MESSAGE_ID)
        elif replace == "garbage":
            data = os.urandom(64)
        return msg, data

    def _await(
        self,
        k: int,
        msg: MonitoringMessage,
        deadline: float,
        sent_at: dict[int, float],
        latencies: list[float],
        report: EmulatorReport,
        until_judged: bool = False,
    ) -> bool:
        """Read answers until the deadline (or, until_judged, until message k's answer is in); True if
        message k was answered on time and correctly."""
        answered = False
        while True:
            now = time.perf_counter()
            self._link.flush(now)
            if now >= deadline or (until_judged and k in self._judged):
                return answered
            due = self._link.next_due()
            timeout = min(deadline, due if due is not None else deadline) - now
            readable, _, _ = select.select([self._sock], [], [], max(timeout, 0.0))
            if readable:
                for cmd, t in self._read(report):
                    seq = cmd.reflected_sequence_counter
                    if seq != k:
                        self._late(seq, t, sent_at, latencies, report)
                    elif k in self._judged:  # a second answer to the same message
                        report.invalid += 1
                    else:
                        latencies.append(t - sent_at[k])
                        answered = self._check(cmd, msg, report)
                        self._judged[k] = "on_time" if answered else "invalid"
                        report.on_time += answered
                        report.invalid += not answered

    def _read(self, report: EmulatorReport) -> list[tuple[CommandMessage, float]]:
        out: list[tuple[CommandMessage, float]] = []
        while True:
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM_BYTES + 1)
            except (BlockingIOError, ConnectionRefusedError):
                return out
            t = time.perf_counter()
            if self._link.cut:
                continue
            if addr[0] != self._client_ip:
                report.foreign += 1
                continue
            report.answers += 1
            try:
                cmd = decode_command(data)
            except FriDecodeError:
                report.invalid += 1
                continue
            self._reflected = cmd.sequence_counter
            out.append((cmd, t))

    def _check(self, cmd: CommandMessage, msg: MonitoringMessage, report: EmulatorReport) -> bool:
        """Is `cmd` the answer the protocol asks for to `msg`? Applies its torque in COMMANDING_ACTIVE."""
        commanding = msg.session_state in COMMANDING_STATES
        expected_q = msg.ipo_q_rad if commanding else msg.commanded_q_rad
        assert expected_q is not None
        if float(np.max(np.abs(cmd.joint_position_rad - expected_q))) > POSITION_TOLERANCE_RAD:
            return False
        if not commanding:
            return True
        if cmd.joint_torque_nm is None:
            return False
        if msg.session_state == SessionState.COMMANDING_ACTIVE and self._policy.state == SessionState.COMMANDING_ACTIVE:
            try:
                self._backend.send_command(cmd.joint_torque_nm)
            except BackendError:
                report.refused_torques += 1
                self._backend.send_command(np.zeros(7))
                return False
            self._tau = cmd.joint_torque_nm
            report.torques_applied += 1
        return True

    def _step(self) -> None:
        if self._policy.state != SessionState.COMMANDING_ACTIVE or self._safety != SafetyState.NORMAL:
            if self._tau.any():
                self._tau = np.zeros(7)
                self._backend.send_command(self._tau)
        self._backend.step()

    def _drain(self, sent_at: dict[int, float], latencies: list[float], report: EmulatorReport, until: float) -> None:
        """Late answers to the last messages, for a short while after the end."""
        while (remaining := until - time.perf_counter()) > 0:
            readable, _, _ = select.select([self._sock], [], [], remaining)
            if not readable:
                break
            for cmd, t in self._read(report):
                self._late(cmd.reflected_sequence_counter, t, sent_at, latencies, report)

    def _late(
        self, seq: int, t: float, sent_at: dict[int, float], latencies: list[float], report: EmulatorReport
    ) -> None:
        """An answer to an earlier message: late if that one was judged missing, else invalid."""
        if self._judged.get(seq) == "missing":
            self._judged[seq] = "late"
            latencies.append(t - sent_at[seq])
            report.late += 1
            report.missing -= 1
        else:
            report.invalid += 1

    def close(self) -> None:
        """Close the socket and the simulation (idempotent)."""
        self._sock.close()
        self._backend.close()
