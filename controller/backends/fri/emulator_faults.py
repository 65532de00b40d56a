"""The FRI emulator's injectable faults and the faulty robot-to-client link that applies them.

Link faults act on the monitoring messages (robot -> client); an answer's round trip grows by the same delay,
and a lost or held-back monitoring message leaves its answer missing. Timed faults (s from the start of the
emulation) are the emulator's: they change what it sends (emulator.py).
"""

from __future__ import annotations

import heapq
import math
import random
import socket
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class EmulatorFaults:
    """loss_percent: each monitoring datagram dropped with this probability (0..100); delay_ms: every datagram
    sent this late; jitter_ms: plus a uniform 0..jitter_ms; reorder_percent: a datagram held back and sent
    after the next one; duplicate_percent: a datagram sent twice. At these times (s, None: never): cut_at_s
    the link is cut both ways for good; quality_drop_at_s the robot reports POOR quality from then on;
    wrong_id_at_s one datagram with the command message's identifier; garbage_at_s one datagram of random
    bytes; idle_at_s the robot application closes the FRI session (IDLE from then on); safety_stop_at_s a
    safety stop (STOP_LEVEL_1, drives off, commanding ends). seed: the random faults' seed."""

    loss_percent: float = 0.0
    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    reorder_percent: float = 0.0
    duplicate_percent: float = 0.0
    cut_at_s: float | None = None
    quality_drop_at_s: float | None = None
    wrong_id_at_s: float | None = None
    garbage_at_s: float | None = None
    idle_at_s: float | None = None
    safety_stop_at_s: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "seed" or value is None:
                continue
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{f.name} must be a finite number >= 0, got {value!r}")
            if f.name.endswith("_percent") and value > 100:
                raise ValueError(f"{f.name} must be 0..100, got {value!r}")
            if f.name.endswith("_ms") and value > 1000:
                raise ValueError(f"{f.name} must be at most 1000 ms, got {value!r}")

    def describe(self) -> str:
        """The faults set, one line ('none' if none)."""
        default = EmulatorFaults()
        parts = []
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name != "seed" and value is not None and value != getattr(default, f.name):
                parts.append(f"{f.name}={value:g}")
        return ", ".join(parts) or "none"


@dataclass
class LinkCounts:
    """What the link did: datagrams sent on the wire, dropped (loss), duplicated, reordered (held back),
    delayed, dropped because the link was cut."""

    sent: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    delayed: int = 0
    cut: int = 0


class FaultyLink:
    """Sends datagrams from `sock` to `address` with the loss, delay, jitter, reordering and duplication of
    `faults`; send() queues, flush(now) puts on the wire what is due (times in s, one clock)."""

    def __init__(self, sock: socket.socket, address: tuple[str, int], faults: EmulatorFaults) -> None:
        self._sock, self._address, self._faults = sock, address, faults
        self._rng = random.Random(faults.seed)
        self._queue: list[tuple[float, int, bytes]] = []
        self._order = 0
        self._held: bytes | None = None
        self.cut = False
        self.counts = LinkCounts()

    def send(self, data: bytes, now: float) -> None:
        """Queue one datagram (or drop, duplicate, hold it back) as the faults say."""
        f, rng = self._faults, self._rng
        if self.cut:
            self.counts.cut += 1
            return
        if f.loss_percent and rng.random() * 100 < f.loss_percent:
            self.counts.dropped += 1
            return
        if self._held is None and f.reorder_percent and rng.random() * 100 < f.reorder_percent:
            self._held = data  # goes out right after the next datagram
            self.counts.reordered += 1
            return
        copies = 2 if f.duplicate_percent and rng.random() * 100 < f.duplicate_percent else 1
        self.counts.duplicated += copies - 1
        delay_s = (f.delay_ms + (rng.uniform(0.0, f.jitter_ms) if f.jitter_ms else 0.0)) * 1e-3
        if delay_s > 0:
            self.counts.delayed += 1
        for _ in range(copies):
            self._push(now + delay_s, data)
        if self._held is not None:
            self._push(now + delay_s, self._held)
            self._held = None

    def _push(self, due: float, data: bytes) -> None:
        self._order += 1
        heapq.heappush(self._queue, (due, self._order, data))

    def next_due(self) -> float | None:
        """When the next queued datagram is due (None: nothing queued)."""
        return self._queue[0][0] if self._queue else None

    def flush(self, now: float) -> None:
        """Send every queued datagram due by `now`, in order."""
        while self._queue and self._queue[0][0] <= now:
            _, _, data = heapq.heappop(self._queue)
            if self.cut:
                self.counts.cut += 1
                continue
            try:
                self._sock.sendto(data, self._address)
                self.counts.sent += 1
            except OSError:  # nobody listening (ICMP port unreachable on a later send): as on a real link, lost
                self.counts.dropped += 1
