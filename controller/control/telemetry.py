"""Telemetry out and commands in, over UDP datagrams on loopback.

Why UDP: the control loop must never wait for a listener. A datagram socket in non-blocking mode either
hands the datagram to the kernel or fails at once (no listener, full buffer), and the loop counts it as dropped
and goes on: a slow or absent server loses telemetry, never ticks. There is no connection to lose, so the loop
is unaffected when the server restarts; the server finds the stream again on the same port. Each datagram is
one JSON object, well under the 64 KiB limit. TCP, pipes or a multiprocessing queue can all block the writer
when the reader stalls, and shared memory would need a lock or a ring buffer of our own.

Commands come the same way: the control process binds a UDP port and polls it without blocking once per tick;
their names and shapes are in controller.control.commands (a datagram whose "command" is not one of them is
rejected).
"""

from __future__ import annotations

import json
import socket
from typing import Any

import msgspec

from controller.control.commands import COMMANDS
from controller.errors import ControllerError

_ENCODER = msgspec.json.Encoder()


class TelemetryPublisher:
    """Sends at most `rate_hz` datagrams per second (of backend time) to `address` (host, port); None: off."""

    def __init__(self, address: tuple[str, int] | None, rate_hz: float = 50.0) -> None:
        self.address = address
        self.period_s = 1.0 / rate_hz
        self._next_s = -1.0
        self.sent = 0
        self.dropped = 0
        self._sock: socket.socket | None = None
        if address is not None:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.setblocking(False)

    def due(self, t_s: float) -> bool:
        """Whether a message at backend time t_s would be sent (so the caller builds it only then)."""
        return self._sock is not None and t_s >= self._next_s

    def publish(self, t_s: float, message: dict[str, Any]) -> None:
        if self._sock is None or self.address is None:
            return
        self._next_s = max(self._next_s + self.period_s, t_s) if self._next_s >= 0 else t_s + self.period_s
        try:
            self._sock.sendto(_ENCODER.encode(message), self.address)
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
    no command sent right after the start is lost), and returns pending commands."""

    def __init__(self, address: tuple[str, int] | None, fd: int | None = None) -> None:
        self._sock: socket.socket | None = None
        self.port: int | None = None
        self.rejected = 0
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

    def poll(self) -> list[dict[str, Any]]:
        """All commands received since the last poll (malformed datagrams are counted in .rejected)."""
        out: list[dict[str, Any]] = []
        while self._sock is not None:
            try:
                data = self._sock.recv(65536)
            except BlockingIOError:
                break
            except OSError:
                break
            try:
                message = json.loads(data)
            except (ValueError, UnicodeDecodeError):
                self.rejected += 1
                continue
            if isinstance(message, dict) and message.get("command") in COMMANDS:
                out.append(message)
            else:
                self.rejected += 1
        return out

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


def send_command(port: int, command: dict[str, Any], host: str = "127.0.0.1") -> None:
    """Send one command to a control process (for the server, the CLI and tests)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.sendto(json.dumps(command).encode(), (host, port))
