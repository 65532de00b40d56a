"""Authenticated datagrams between the server and a control process: a per-session key, a MAC, a counter.

Every command to a control process and every telemetry datagram from it carries a MAC made with a key only the
server and that process know; the receiver takes a datagram only if its MAC verifies and its counter is above
the last one it took. Anything else (forged, replayed, malformed, oversized) is counted by reason and dropped.

Why a key and a MAC over UDP on loopback, and not a channel only the two share (a socketpair or inherited
pipes): the server restarts and adopts the sessions still running (app/sessions/supervisor.py). An inherited
socketpair dies with the server that held its other end, so after a restart the server could neither stop,
pause nor hear a running session; with a key it keeps (an owner-only file in its owner-only data folder) it
speaks to it again. UDP keeps the loop's guarantees unchanged (controller.control.telemetry): sending never
blocks, a command sent before the process has started waits in its inherited socket, the loop needs no server.

The key: KEY_BYTES random bytes per session (`new_key`), made by the server at launch and handed to the control
process in that process's environment only (KEY_ENV, hex). The control process removes it from its environment
at once (`take_key_from_environment`), so the helper processes it spawns (log writer, zone helper) never see
it. It is never on a command line, in the session config (which is attached to the session log) or in a file
another user can read. Each direction has a key of its own derived from it, so a telemetry datagram can never
pass as a command.

A datagram: MAGIC (4 bytes) | counter (8, big endian) | tag (32) | payload, with
tag = HMAC-SHA256(direction key, MAGIC | counter | payload). Counters increase strictly per sending process
(`next_counter`: the wall clock in ns, or the last one plus one), so a sender that restarts goes on above its
old counters; the receiver keeps the highest counter it took. The control process reports the last command
counter it took in its telemetry, so a restarted server whose clock stepped back resumes above it
(Sealer.advance_past).

Cost in the loop: one HMAC-SHA256 per datagram received (~1.5 us for a command; 100 us for a 64 KB datagram
measured, SHA-NI): the receiver handles at most MAX_PER_POLL datagrams and POLL_BUDGET_BYTES per tick, so a
flood costs a bounded time per tick and the rest waits in the socket (docs/security.md).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import threading
import time
from collections import Counter
from typing import Literal

from controller.errors import ControllerError

KEY_BYTES = 32
KEY_ENV = "CUFFGUARD_SESSION_KEY"  # the key, hex, in the control process's environment (removed at once)
MAGIC = b"CGd1"
HEADER_BYTES = len(MAGIC) + 8
TAG_BYTES = 32
OVERHEAD_BYTES = HEADER_BYTES + TAG_BYTES
MAX_DATAGRAM_BYTES = 65507  # UDP over IPv4; larger ones cannot be sent, and a receiver reads at most this + 1
Direction = Literal["command", "telemetry"]
# Why a datagram was refused: over MAX_DATAGRAM_BYTES (or the receiver's own bound); too short, wrong magic, or a
# payload that is not a valid message; a MAC that does not verify; a counter not above the last one taken.
REASONS: tuple[str, ...] = ("oversized", "malformed", "forged", "replayed")

_counter_lock = threading.Lock()
_last_counter = 0


class ChannelError(ControllerError):
    """A key that is missing or not a key."""


def new_key() -> bytes:
    """A fresh session key (KEY_BYTES from the operating system's random source)."""
    return secrets.token_bytes(KEY_BYTES)


def parse_key(text: str) -> bytes:
    """A key from its hex form (KEY_BYTES * 2 hex digits)."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise ChannelError(f"a session key is {KEY_BYTES * 2} hex digits ({KEY_BYTES} bytes)")
    return key


def take_key_from_environment() -> bytes | None:
    """The session key from KEY_ENV, removed from this process's environment (None when it is not set)."""
    text = os.environ.pop(KEY_ENV, None)
    return None if text is None else parse_key(text)


def next_counter(floor: int = 0) -> int:
    """A counter above every one this process made before, and above `floor`: time.time_ns() or one more."""
    global _last_counter
    with _counter_lock:
        _last_counter = max(time.time_ns(), _last_counter + 1, floor + 1)
        return _last_counter


def _direction_key(key: bytes, direction: Direction) -> bytes:
    if len(key) != KEY_BYTES:
        raise ChannelError(f"a session key is {KEY_BYTES} bytes, got {len(key)}")
    return hmac.digest(key, b"cuffguard " + direction.encode(), hashlib.sha256)


class Sealer:
    """Makes the datagrams of one direction: seal(payload) -> bytes."""

    def __init__(self, key: bytes, direction: Direction) -> None:
        self._key = _direction_key(key, direction)
        self._floor = 0

    def advance_past(self, counter: int) -> None:
        """Make every later counter larger than `counter` (the receiver's last one, when it says so)."""
        self._floor = max(self._floor, counter)

    def seal(self, payload: bytes) -> bytes:
        header = MAGIC + next_counter(self._floor).to_bytes(8, "big")
        return header + hmac.digest(self._key, header + payload, hashlib.sha256) + payload


class Opener:
    """Checks the datagrams of one direction: open(datagram) -> payload, or None (counted in .rejected)."""

    def __init__(self, key: bytes, direction: Direction, max_bytes: int = MAX_DATAGRAM_BYTES) -> None:
        self._key = _direction_key(key, direction)
        self.max_bytes = max_bytes
        self.last_counter = 0  # of the last datagram taken
        self.accepted = 0
        self.rejected: Counter[str] = Counter()

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def reject(self, reason: str) -> None:
        """Count a datagram refused by reason (one of REASONS; also for a payload the caller finds invalid)."""
        self.rejected[reason] += 1

    def open(self, datagram: bytes | memoryview) -> bytes | None:
        n = len(datagram)
        if n > self.max_bytes:
            self.reject("oversized")
            return None
        if n < OVERHEAD_BYTES or datagram[: len(MAGIC)] != MAGIC:
            self.reject("malformed")
            return None
        header = bytes(datagram[:HEADER_BYTES])
        counter = int.from_bytes(header[len(MAGIC) :], "big")
        if counter <= self.last_counter:  # cheap, before the MAC: a flood of old datagrams costs no hashing
            self.reject("replayed")
            return None
        payload = bytes(datagram[OVERHEAD_BYTES:])
        tag = hmac.digest(self._key, header + payload, hashlib.sha256)
        if not hmac.compare_digest(tag, bytes(datagram[HEADER_BYTES:OVERHEAD_BYTES])):
            self.reject("forged")
            return None
        self.last_counter = counter
        self.accepted += 1
        return payload
