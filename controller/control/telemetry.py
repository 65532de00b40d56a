"""Telemetry out and commands in, over UDP datagrams on loopback.

Why UDP: the control loop must never wait for a listener. A datagram socket in non-blocking mode either
hands the datagram to the kernel or fails at once (no listener, full buffer), and the loop counts it as dropped
and goes on: a slow or absent server loses telemetry, never ticks. There is no connection to lose, so the loop
is unaffected when the server restarts; the server finds the stream again on the same port. Each datagram is
one JSON object, well under the 64 KiB limit. TCP, pipes or a multiprocessing queue can all block the writer
when the reader stalls, and shared memory would need a lock or a ring buffer of our own.

Commands come the same way: the control process binds a UDP port and polls it without blocking once per tick;
their names and shapes are in controller.control.commands (a datagram whose payload is not one of them is
rejected).

Both ways are authenticated (controller.control.channel): every datagram is sealed with the session's key and
a counter, and the receiver drops (and counts, by reason) any that is oversized, malformed, forged or replayed.
Without a key there is no command port and no telemetry: a control process never takes an unauthenticated
command. The command receiver handles at most MAX_PER_POLL datagrams and POLL_BUDGET_BYTES per tick, so a flood
of datagrams costs the loop a bounded time (~0.1 ms per tick at worst, docs/security.md) and never blocks it.
"""

from __future__ import annotations

import json
import socket
from typing import Any

import msgspec

from controller.control.channel import HEADER_BYTES, MAGIC, MAX_DATAGRAM_BYTES, Opener, Sealer
from controller.control.commands import CommandError, parse_command
from controller.errors import ControllerError

_ENCODER = msgspec.json.Encoder()
MAX_PER_POLL = 8  # datagrams handled per tick; the rest wait in the socket for the next tick
POLL_BUDGET_BYTES = 65536  # bytes handled (and hashed) per tick
MAX_COMMAND_BYTES = 49152  # larger command datagrams are refused unread; a zone set's JSON: ~17 kB (demo maps)


class TelemetryPublisher:
    """Sends at most `rate_hz` datagrams per second (of backend time) to `address` (host, port), sealed with
    `key` (controller.control.channel); address None: off."""

    def __init__(self, address: tuple[str, int] | None, rate_hz: float = 50.0, key: bytes | None = None) -> None:
        self.address = address
        self.period_s = 1.0 / rate_hz
        self._next_s = -1.0
        self.sent = 0
        self.dropped = 0
        self._sock: socket.socket | None = None
        self._sealer: Sealer | None = None
        if address is not None:
            if key is None:
                raise ControllerError("telemetry needs the session key (controller.control.channel)")
            self._sealer = Sealer(key, "telemetry")
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.setblocking(False)

    def due(self, t_s: float) -> bool:
        """Whether a message at backend time t_s would be sent (so the caller builds it only then)."""
        return self._sock is not None and t_s >= self._next_s

    def publish(self, t_s: float, message: dict[str, Any]) -> None:
        if self._sock is None or self.address is None or self._sealer is None:
            return
        self._next_s = max(self._next_s + self.period_s, t_s) if self._next_s >= 0 else t_s + self.period_s
        try:
            self._sock.sendto(self._sealer.seal(_ENCODER.encode(message)), self.address)
            self.sent += 1
        except OSError:  # no listener (ECONNREFUSED), full buffer (EAGAIN, ENOBUFS): lose it, never wait
            self.dropped += 1

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class CommandReceiver:
    """Binds UDP `address` (host, port; port 0 picks a free one, see .port), or takes the bound UDP socket of
    file descriptor `fd` (inherited from the launcher, which bound it before starting this process, so that
    no command sent right after the start is lost), and returns the pending commands that `key` authenticates
    (the others are counted in .opener.rejected, by reason)."""

    def __init__(self, address: tuple[str, int] | None, fd: int | None = None, key: bytes | None = None) -> None:
        self._sock: socket.socket | None = None
        self.port: int | None = None
        self._buffer = bytearray(MAX_DATAGRAM_BYTES + 1)
        self.opener: Opener | None = None
        if (fd is not None or address is not None) and key is None:
            raise ControllerError("a command port needs the session key (controller.control.channel)")
        if key is not None:
            self.opener = Opener(key, "command", max_bytes=MAX_COMMAND_BYTES)
        if fd is not None:
            try:
                self._sock = socket.socket(fileno=fd)
            except OSError as exc:
                raise ControllerError(f"command_fd {fd} is not an open socket ({exc.strerror})") from exc
            if self._sock.type != socket.SOCK_DGRAM:
                self._sock.detach()
                raise ControllerError(f"command_fd {fd} is not a UDP socket")
        elif address is not None:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.bind(address)
        if self._sock is not None:
            self._sock.setblocking(False)
            self.port = self._sock.getsockname()[1]

    @property
    def rejected(self) -> int:
        """Datagrams refused so far (forged, replayed, malformed, oversized)."""
        return 0 if self.opener is None else self.opener.rejected_total

    @property
    def last_counter(self) -> int:
        """The counter of the last command taken (the server's sender goes on above it)."""
        return 0 if self.opener is None else self.opener.last_counter

    def poll(self) -> list[dict[str, Any]]:
        """The authenticated, well-formed commands received since the last poll, at most MAX_PER_POLL datagrams
        and POLL_BUDGET_BYTES per call (the rest stay queued in the socket for the next)."""
        out: list[dict[str, Any]] = []
        budget = POLL_BUDGET_BYTES
        view = memoryview(self._buffer)
        for _ in range(MAX_PER_POLL):
            if self._sock is None or self.opener is None or budget <= 0:
                break
            try:
                n = self._sock.recv_into(self._buffer)
            except OSError:  # BlockingIOError: nothing more this tick
                break
            budget -= n
            payload = self.opener.open(view[:n])
            if payload is None:
                continue
            try:
                out.append(parse_command(payload))
            except CommandError:
                self.opener.reject("malformed")
        return out

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class CommandSender:
    """Sends commands to one control process's UDP port, sealed with its session key (the server keeps one per
    session; sending never blocks: a full socket buffer raises OSError at once)."""

    def __init__(self, port: int, key: bytes, host: str = "127.0.0.1") -> None:
        self.address = (host, port)
        self.sealer = Sealer(key, "command")
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)

    def send(self, command: dict[str, Any]) -> int:
        """Send one command (a builder's dict from controller.control.commands); returns its counter."""
        datagram = self.sealer.seal(json.dumps(command, allow_nan=False).encode())
        self._sock.sendto(datagram, self.address)
        return int.from_bytes(datagram[len(MAGIC) : HEADER_BYTES], "big")

    def close(self) -> None:
        self._sock.close()


def send_command(port: int, command: dict[str, Any], key: bytes, host: str = "127.0.0.1") -> int:
    """Send one command to a control process (for the CLI and tests; the server keeps a CommandSender)."""
    sender = CommandSender(port, key, host)
    try:
        return sender.send(command)
    finally:
        sender.close()


def open_telemetry(opener: Opener, datagram: bytes | memoryview) -> dict[str, Any] | None:
    """A telemetry datagram's message if `opener` (direction "telemetry") authenticates it and it is one JSON
    object with no NaN or Infinity; else None (counted in opener.rejected)."""
    payload = opener.open(datagram)
    if payload is None:
        return None
    try:
        message = _TELEMETRY_DECODER.decode(payload.decode("utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError):
        message = None
    if not isinstance(message, dict):
        opener.reject("malformed")
        return None
    return message


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} in telemetry")


_TELEMETRY_DECODER = json.JSONDecoder(parse_constant=_refuse_constant)
