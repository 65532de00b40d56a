"""Zone swaps: a new safety field built off the loop, in a helper process, and handed over at a tick boundary.

A swap is asked for by a command (controller.control.commands): "threshold" (zones computed from the session's
maps for the new threshold) or "zones" (a ready zone set for the session's AR grid). The loop polls `take()`
once per tick and swaps the field in; a refused swap (bad zones, a failed helper) leaves the field as it was.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

import numpy as np

from controller.control.commands import Command
from controller.errors import ControllerError, ZoneError
from controller.safety import RangeOfMotion, SafetyField
from controller.zones import ZoneSet, compute_zones


class ZoneSwapper:
    """Builds a new safety field in a helper process and hands it over at a tick boundary.

    A request is a new threshold (the zones are computed from the session's maps) or a ready zone set (its JSON
    dict, which must be for the session's AR grid). Building a field takes ~0.3 s of Python (zones ~0.2 s, the
    field ~0.1 s, measured on the demo maps). In a thread of this process it shared the GIL with the loop (and
    a 200 Hz session whose threshold was changed while a browser rendered on the same machine went to the safe
    state, 11 of 200 ticks late). So it runs in one spawned process (started on the first request, at normal
    priority, given the maps once), which shares only the CPU; the finished field comes back pickled (~1.3 MB,
    ~1.4 ms to load, in a thread here). A session that can take commands starts the helper at its start
    (`warm()`), so a clinician's first threshold change takes ~0.3 s like the later ones, not the ~2 s of
    starting it.
    Why normal priority (nice 0), not below it: a lowered threshold is a safety change that must not wait
    behind other work (a map job, a browser). At nice +10, with three CPU-bound processes beside it (load 3-5,
    2026-12-15), a threshold took 14-19 s to swap in; at nice 0, 1.7-4.7 s. The loop is above it either way
    where SCHED_FIFO is permitted; where it is not, the helper's ~0.3 s of CPU per change competes with the
    loop as any other process does.
    The threads here (submit, result) run at normal priority, not the loop's SCHED_FIFO (SCHED_RESET_ON_FORK
    applies to threads too, measured): they hold the GIL only for the pickling, a few ms per swap.
    """

    def __init__(self, maps: Any, method: str, rom: RangeOfMotion | None = None) -> None:
        self._args = (maps, method, rom)
        self._pool: ProcessPoolExecutor | None = None
        self._ready: tuple[str, SafetyField | None, str, bytes] | None = None
        self._lock = threading.Lock()
        self._closed = False
        self._warmed: Future[None] | None = None  # the helper's first (no-op) task: done once it has started
        self._warming: threading.Thread | None = None

    def request(self, command: dict[str, Any]) -> None:
        """Start building the field of `command`; returns at once. The submit runs in a thread of its own:
        starting the helper writes the maps to its pipe, which blocks until the new process has imported its
        modules (1.1 s measured: a tick that long when it ran in the loop)."""
        threading.Thread(target=self._submit, args=(command,), name="zone-submit", daemon=True).start()

    def warm(self) -> None:
        """Start the helper process now, in a thread of its own (returns at once); nothing is swapped."""
        self._warming = threading.Thread(target=self._start, name="zone-warm", daemon=True)
        self._warming.start()

    def wait_warm(self, timeout_s: float) -> bool:
        """Wait up to timeout_s (s) for the helper that warm() started; True once it runs. A session waits before
        its first tick (controller.control.session, after the rest of its start-up, which the spawn overlaps):
        started beside the loop, the spawn (the maps pickled to the new process under the GIL) stalled the first
        ticks by 5-45 ms, and 8 of 34 real-time sessions started from the server on a loaded machine ended in
        the deadline safe state within 60 ms (2026-12-15)."""
        t_end = time.monotonic() + timeout_s
        if self._warming is not None:
            self._warming.join(max(0.0, t_end - time.monotonic()))
        ready = self._warmed
        if ready is None:
            return False
        try:
            ready.result(timeout=max(0.0, t_end - time.monotonic()))
        except Exception:  # not up in time, or it could not start: a later request reports it and is refused
            return False
        return True

    def _start(self) -> ProcessPoolExecutor | None:
        """The helper pool, started if need be and given a no-op so that its process exists; None once closed."""
        with self._lock:
            if self._closed:
                return None  # the session has ended: no helper is started any more
            if self._pool is None:
                ctx = mp.get_context("spawn")
                self._pool = ProcessPoolExecutor(1, mp_context=ctx, initializer=_zone_worker_init, initargs=self._args)
                self._warmed = self._pool.submit(_zone_worker_ready)  # spawns the process (on its first task)
            return self._pool

    def _submit(self, command: dict[str, Any]) -> None:
        label = f"{command.get('command')} {command.get('threshold', '')}".strip()
        pool = self._start()
        if pool is None:
            return

        def done(future: Future[tuple[str, SafetyField, bytes]]) -> None:
            try:
                name, field, zones_json = future.result()
                ready: tuple[str, SafetyField | None, str, bytes] = (name, field, "", zones_json)
            except (ControllerError, ValueError, TypeError) as exc:
                ready = (label, None, str(exc), b"")
            except Exception as exc:  # the helper process died or could not start: refuse this swap, go on
                ready = (label, None, f"zone helper failed: {type(exc).__name__}: {exc}", b"")
            with self._lock:
                self._ready = ready

        try:
            pool.submit(_zone_worker_build, command).add_done_callback(done)
        except Exception as exc:  # the helper could not start (or was shut down): refuse this swap, go on
            with self._lock:
                self._ready = (label, None, f"zone helper failed: {type(exc).__name__}: {exc}", b"")

    def take(self) -> tuple[str, SafetyField | None, str, bytes] | None:
        """(label, field or None, error, the zone set's JSON) of the newest finished request, once. Never waits:
        while the helper starts (its spawn holds the lock for ~1 s, many on a busy machine) it returns None and
        the loop asks again next tick. Waiting stalled the first ticks of a session that can take commands by
        that long: harmless on the stand-in, which waits too, but a robot over FRI drops the connection's quality
        below GOOD after 11 missed answers (found: a session started from the server on the FRI robot entry)."""
        if not self._lock.acquire(blocking=False):
            return None
        try:
            ready, self._ready = self._ready, None
        finally:
            self._lock.release()
        return ready

    def close(self) -> None:
        with self._lock:
            self._closed = True
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)


_zone_worker_args: tuple[Any, str, RangeOfMotion | None] | None = None


def _zone_worker_init(maps: Any, method: str, rom: RangeOfMotion | None) -> None:
    global _zone_worker_args
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the control process handles Ctrl-C
    _zone_worker_args = (maps, method, rom)


def _zone_worker_ready() -> None:
    """The warm-up task: nothing (the helper's initializer has run)."""


def _zone_worker_build(command: dict[str, Any]) -> tuple[str, SafetyField, bytes]:
    assert _zone_worker_args is not None
    maps, method, rom = _zone_worker_args
    if command["command"] == Command.ZONES:
        zones = ZoneSet.from_dict(command.get("zones") or {})
        if len(zones) != len(maps.ar) or not np.array_equal(zones.ar, maps.ar):
            raise ZoneError("the zone set is for another AR grid than the session's maps")
        field = SafetyField(zones, rom=rom)
        return f"zone set for threshold {zones.threshold}", field, field.zones.to_json().encode()
    threshold = command.get("threshold")
    field = make_field(maps, threshold, method, rom)
    return f"threshold {threshold}", field, field.zones.to_json().encode()


def make_field(maps: Any, threshold: Any, method: str, rom: RangeOfMotion | None = None) -> SafetyField:
    """The safety field of `maps` for a threshold, within the patient's range of motion (default: the thesis's)."""
    return SafetyField(compute_zones(maps, threshold, method=method), rom=rom)
