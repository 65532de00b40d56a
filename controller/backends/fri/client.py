"""FriClient: the client side of a FRI 1.15 connection over UDP (PROTOCOL.md "What the client does").

The robot sends a monitoring message every send period; the client answers every receiveMultiplier-th one
with a command message built for the session state: MONITORING_*: commandedJointPosition; COMMANDING_*:
the robot's interpolated position (ipoData.jointPosition) plus the joint torque (torque mode) or the wrench
(wrench mode); IDLE: no answer. Unlike KUKA's client it never blocks without a timeout: receive() waits at
most timeout_s and raises FriFault("timeout") (a silent robot is a fault).

Datagram policy (counted in `stats`): from another host than robot_host: ignored; a duplicate of the last
sequence counter: dropped; older than the last (reordered): dropped, FriFault("out_of_order") after more
than max_stale in a row; a gap in the sequence counters: counted as lost, FriFault("lost") if one gap
misses more than max_lost messages; undecodable: FriFault("undecodable") (after max_undecodable in a row,
0 by default, as KUKA's client stops at once); another messageIdentifier: FriFault("wrong_identifier").
"""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controller.backends.fri.errors import FriDecodeError, FriFault, FriIdentifierError
from controller.backends.fri.protocol import (
    COMMANDING_STATES,
    MAX_DATAGRAM_BYTES,
    ClientCommandMode,
    CommandMessage,
    MonitoringMessage,
    SessionState,
    decode_monitoring,
    encode_command,
)

DEFAULT_PORT = 30200
_U32 = 1 << 32


@dataclass
class ClientStats:
    """What the client saw. received: accepted monitoring messages; answers: command messages sent;
    lost: sequence counters skipped; duplicates, stale (older than the last, dropped), foreign (other hosts,
    ignored; their addresses in foreign_hosts), undecodable datagrams; states: every session state in the
    order entered."""

    received: int = 0
    answers: int = 0
    lost: int = 0
    duplicates: int = 0
    stale: int = 0
    foreign: int = 0
    undecodable: int = 0
    states: list[SessionState] = field(default_factory=list)
    foreign_hosts: set[str] = field(default_factory=set)


class FriClient:
    """The FRI client: a UDP socket bound on `port` (all interfaces, or bind_host).

    port: 1..65535 (the robot side's configured port; 0: any free port, see `port`); robot_host: accept
    datagrams from this host only (name or IPv4 address; None: from anyone, answering the last sender);
    timeout_s: the longest receive() waits for a message (> 0, s); max_lost: missing messages survived in one
    gap; max_stale: stale datagrams survived in a row; max_undecodable: undecodable datagrams survived in a
    row; on_state(old, new): called on every change of session state. ValueError on bad arguments, OSError
    if the port cannot be bound.
    """

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        robot_host: str | None = None,
        *,
        bind_host: str = "",
        timeout_s: float = 0.01,
        max_lost: int = 2,
        max_stale: int = 2,
        max_undecodable: int = 0,
        on_state: Callable[[SessionState | None, SessionState], None] | None = None,
    ) -> None:
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise ValueError(f"port must be 0..65535, got {port!r}")
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            raise ValueError(f"timeout_s must be a positive number of seconds, got {timeout_s!r}")
        for name, value in (("max_lost", max_lost), ("max_stale", max_stale), ("max_undecodable", max_undecodable)):
            if not (isinstance(value, int) and value >= 0):
                raise ValueError(f"{name} must be a count >= 0, got {value!r}")
        self._robot_ip = socket.gethostbyname(robot_host) if robot_host else None
        self._timeout_s = float(timeout_s)
        self._max_lost, self._max_stale, self._max_undecodable = max_lost, max_stale, max_undecodable
        self._on_state = on_state
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((bind_host, port))
        except OSError:
            self._sock.close()
            raise
        self.stats = ClientStats()
        self._last: MonitoringMessage | None = None
        self._peer: tuple[str, int] | None = None
        self._answered = True
        self._since_answer = 0
        self._sequence = 0
        self._stale_run = 0
        self._undecodable_run = 0
        self._closed = False

    @property
    def port(self) -> int:
        """The local UDP port the client listens on."""
        port: int = self._sock.getsockname()[1]
        return port

    @property
    def last(self) -> MonitoringMessage | None:
        """The last accepted monitoring message (None before the first)."""
        return self._last

    @property
    def session_state(self) -> SessionState | None:
        """The session state of the last accepted message."""
        return None if self._last is None else self._last.session_state

    @property
    def peer(self) -> tuple[str, int] | None:
        """(host, port) the last accepted message came from: where answers go."""
        return self._peer

    def receive(self, timeout_s: float | None = None) -> MonitoringMessage:
        """The next monitoring message in sequence (waits at most timeout_s, default the client's). FriFault
        on timeout or a datagram beyond the tolerances (module docstring)."""
        if self._closed:
            raise FriFault("closed", "the FRI client is closed")
        wait_s = self._timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + wait_s
        while True:
            data, addr = self._recv(deadline, wait_s)
            if self._robot_ip is not None and addr[0] != self._robot_ip:
                self.stats.foreign += 1
                self.stats.foreign_hosts.add(addr[0])
                continue
            msg = self._decode(data)
            if msg is None or not self._in_sequence(msg):
                continue
            self._accept(msg, addr)
            return msg

    def _recv(self, deadline: float, wait_s: float) -> tuple[bytes, tuple[str, int]]:
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                raise FriFault("timeout", f"no FRI monitoring message within {1000 * wait_s:.1f} ms")
            self._sock.settimeout(remaining)  # poll() then recvfrom(): never blocks past the deadline
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM_BYTES + 1)
                return data, addr
            except TimeoutError:
                raise FriFault("timeout", f"no FRI monitoring message within {1000 * wait_s:.1f} ms") from None
            except ConnectionRefusedError:  # an ICMP "port unreachable" for an earlier answer
                continue

    def _decode(self, data: bytes) -> MonitoringMessage | None:
        try:
            msg = decode_monitoring(data)
        except FriIdentifierError as exc:
            raise FriFault("wrong_identifier", f"the robot sent an incompatible message: {exc}") from exc
        except FriDecodeError as exc:
            self.stats.undecodable += 1
            self._undecodable_run += 1
            if self._undecodable_run > self._max_undecodable:
                raise FriFault("undecodable", f"an undecodable FRI datagram ({len(data)} bytes): {exc}") from exc
            return None
        self._undecodable_run = 0
        return msg

    def _in_sequence(self, msg: MonitoringMessage) -> bool:
        if self._last is None:
            return True
        delta = (msg.sequence_counter - self._last.sequence_counter) % _U32
        if delta == 0:
            self.stats.duplicates += 1
            return False
        if delta >= _U32 // 2:
            self.stats.stale += 1
            self._stale_run += 1
            if self._stale_run > self._max_stale:
                raise FriFault(
                    "out_of_order",
                    f"{self._stale_run} FRI messages in a row older than sequence {self._last.sequence_counter} "
                    f"(tolerance {self._max_stale})",
                )
            return False
        self._stale_run = 0
        if delta - 1 > self._max_lost:
            self.stats.lost += delta - 1
            raise FriFault(
                "lost",
                f"{delta - 1} FRI messages missing before sequence {msg.sequence_counter} (tolerance {self._max_lost})",
            )
        self.stats.lost += delta - 1
        return True

    def _accept(self, msg: MonitoringMessage, addr: tuple[str, int]) -> None:
        old = self.session_state
        self._last, self._peer = msg, addr
        self.stats.received += 1
        self._since_answer += 1
        self._answered = False
        if msg.session_state != old:
            self.stats.states.append(msg.session_state)
            if self._on_state is not None:
                self._on_state(old, msg.session_state)

    @property
    def answer_due(self) -> bool:
        """True when the last message is to be answered: not yet answered, not IDLE, and the
        receiveMultiplier-th message since the last answer."""
        msg = self._last
        if msg is None or self._answered or msg.session_state == SessionState.IDLE:
            return False
        return self._since_answer >= max(1, msg.receive_multiplier or 1)

    def answer(self, joint_torque_nm: object = None, wrench: object = None) -> CommandMessage | None:
        """Send the state-correct answer to the last message; returns it, or None when none is due
        (answer_due). In MONITORING states the torque and wrench are ignored (only the position is sent); in
        COMMANDING states: joint_torque_nm (7,) Nm in torque mode, wrench (6,) in wrench mode, required by
        the robot's clientCommandMode (ValueError if missing or not finite; FriFault("undecodable") if the
        robot sent no ipoData.jointPosition)."""
        if self._closed:
            raise FriFault("closed", "the FRI client is closed")
        if not self.answer_due:
            return None
        msg = self._last
        assert msg is not None and self._peer is not None
        tau = wr = None
        if msg.session_state in COMMANDING_STATES:
            if msg.ipo_q_rad is None:
                raise FriFault("undecodable", "a COMMANDING message without ipoData.jointPosition")
            q = msg.ipo_q_rad
            mode = msg.client_command_mode
            if mode == ClientCommandMode.TORQUE:
                if joint_torque_nm is None:
                    raise ValueError("the robot is in torque mode: answer(joint_torque_nm=...) is required")
                tau = np.asarray(joint_torque_nm, dtype=float)
            elif mode == ClientCommandMode.WRENCH:
                if wrench is None:
                    raise ValueError("the robot is in wrench mode: answer(wrench=...) is required")
                wr = np.asarray(wrench, dtype=float)
        else:
            q = msg.commanded_q_rad if msg.commanded_q_rad is not None else msg.measured_q_rad
        cmd = CommandMessage(
            sequence_counter=self._sequence,
            reflected_sequence_counter=msg.sequence_counter,
            joint_position_rad=q,
            joint_torque_nm=tau,
            wrench=wr,
        )
        data = encode_command(cmd)  # ValueError if a command value is not finite or not (7,) / (6,)
        self._sock.sendto(data, self._peer)
        self._sequence = (self._sequence + 1) % _U32
        self._answered = True
        self._since_answer = 0
        self.stats.answers += 1
        return cmd

    def close(self) -> None:
        """Close the socket (idempotent); receive() and answer() then raise FriFault("closed")."""
        if not self._closed:
            self._closed = True
            self._sock.close()

    def __enter__(self) -> FriClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
