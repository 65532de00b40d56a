"""The session loop: one control process per session and robot, around a backend.

States: running (the safety controller), paused (hold), holding (the safe state, or the end of a session),
stopped. Every tick: read the state, poll commands, compute the command in the current state, send it, log the
tick, publish telemetry when due, advance the backend, check the deadline.

The safe state. Entered on: a non-finite or invalid value anywhere in the tick (a ControllerError from any
stage; a measured joint speed above twice the rated one), a joint command the guard refuses, more than
`max_consecutive_misses` deadline misses in a row or more than `max_miss_fraction` of the last second's ticks
late (real time only), a session log that cannot be written, or an operator stop. In it the robot holds the pose
of the moment of entry with the high stiffness and its damping (twist reference zero), plus the arm-gravity
compensation, through the same command guard (so the command does not jump), for `hold_s`; then the loop stops
and the backend is closed (a real robot then stands on its own controller and brakes). If even the hold cannot
be computed (the robot state itself is not finite or out of range), or the backend is lost (read, send or step
raises), the process commands zero additional torque where it still can and stops at once, leaving the robot to
its own gravity compensation and safety controller. Every entry is logged as an event with its reason, and the
log is closed normally.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, NamedTuple

import numpy as np

from controller.control.config import SessionConfig
from controller.control.controller import SafetyController, TickResult
from controller.control.records import pack_tick, telemetry_message
from controller.control.session_log import SessionLog
from controller.control.telemetry import CommandReceiver, TelemetryPublisher
from controller.errors import ControllerError, ZoneError
from controller.safety import RangeOfMotion, SafetyField
from controller.zones import ZoneSet, compute_zones

RUNNING, PAUSED, HOLDING, STOPPED = "running", "paused", "holding", "stopped"


class SessionOutcome(NamedTuple):
    """How a session ended: reason ("duration", "operator stop", or a safe-state reason), ticks, misses."""

    reason: str
    safe_state: bool
    ticks: int
    deadline_misses: int
    duration_s: float


class Hold:
    """Hold a captured arm pose with high stiffness and damping (the safe state, pause, end of session)."""

    def __init__(self, controller: SafetyController) -> None:
        self.c = controller
        self.impedance = controller.impedance
        self.pose: tuple[np.ndarray, np.ndarray] | None = None

    def capture(self, q: np.ndarray) -> None:
        self.pose = self.c.robot.arm_pose(q)

    def tick(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        R_act, p_act = self.c.robot.arm_pose(q)
        J = self.c.robot.arm_jacobian(q)
        if self.pose is None:
            self.pose = (R_act, p_act)
        R_hold, p_hold = self.pose
        w = self.impedance.wrench(R_hold, p_hold, np.zeros(6), R_act, p_act, J @ dq, high=True)
        F_g, M_g = np.zeros(3), np.zeros(3)
        if self.c.arm_gravity is not None:
            F_g, M_g = self.c.arm_gravity(R_act, p_act)
        return self.c.guard(J.T @ np.concatenate((w.F_base + F_g, w.M_base + M_g))).tau


class DeadlineMonitor:
    """Counts late ticks (a tick starting more than half a period after its schedule)."""

    def __init__(self, dt: float, max_consecutive: int, max_fraction: float) -> None:
        self.dt = dt
        self.max_consecutive = max_consecutive
        self.max_fraction = max_fraction
        self.window: deque[bool] = deque(maxlen=max(1, round(1.0 / dt)))
        self.misses = 0
        self.consecutive = 0

    def record(self, late_s: float) -> str | None:
        """Record one tick's lateness; returns the reason when the budget is exceeded."""
        missed = late_s > 0.5 * self.dt
        self.window.append(missed)
        self.misses += missed
        self.consecutive = self.consecutive + 1 if missed else 0
        if self.consecutive > self.max_consecutive:
            return f"deadline: {self.consecutive} consecutive ticks late"
        if len(self.window) == self.window.maxlen and sum(self.window) > self.max_fraction * len(self.window):
            return f"deadline: {sum(self.window)} of the last {len(self.window)} ticks late"
        return None


class ZoneSwapper:
    """Builds a new safety field in a helper process and hands it over at a tick boundary.

    A request is a new threshold (the zones are computed from the session's maps) or a ready zone set (its JSON
    dict, which must be for the session's AR grid). Building a field takes ~0.3 s of Python (zones ~0.2 s, the
    field ~0.1 s, measured on the demo maps). In a thread of this process it shared the GIL with the loop (and
    a 200 Hz session whose threshold was changed while a browser rendered on the same machine went to the safe
    state, 11 of 200 ticks late). So it runs in one spawned process (started on the first request, at nice +10,
    given the maps once), which shares only the CPU; the finished field comes back pickled (~1.3 MB, ~1.4 ms
    to load, in a thread here). The first swap of a session takes ~2 s (the helper starts), later ones ~0.3 s.
    The threads here (submit, result) run at normal priority, not the loop's SCHED_FIFO (SCHED_RESET_ON_FORK
    applies to threads too, measured): they hold the GIL only for the pickling, a few ms per swap.
    """

    def __init__(self, maps: Any, method: str, rom: RangeOfMotion | None = None) -> None:
        self._args = (maps, method, rom)
        self._pool: ProcessPoolExecutor | None = None
        self._ready: tuple[str, SafetyField | None, str, bytes] | None = None
        self._lock = threading.Lock()
        self._closed = False

    def request(self, command: dict[str, Any]) -> None:
        """Start building the field of `command`; returns at once. The submit runs in a thread of its own:
        starting the helper writes the maps to its pipe, which blocks until the new process has imported its
        modules (1.1 s measured: a tick that long when it ran in the loop)."""
        threading.Thread(target=self._submit, args=(command,), name="zone-submit", daemon=True).start()

    def _submit(self, command: dict[str, Any]) -> None:
        label = f"{command.get('command')} {command.get('threshold', '')}".strip()
        with self._lock:
            if self._closed:
                return  # the session has ended: no helper is started any more
            if self._pool is None:
                ctx = mp.get_context("spawn")
                self._pool = ProcessPoolExecutor(1, mp_context=ctx, initializer=_zone_worker_init, initargs=self._args)
            pool = self._pool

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
        """(label, field or None, error, the zone set's JSON) of the newest finished request, once."""
        with self._lock:
            ready, self._ready = self._ready, None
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
    os.nice(10)  # below the control loop, which it shares the machine with
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the control process handles Ctrl-C
    _zone_worker_args = (maps, method, rom)


def _zone_worker_build(command: dict[str, Any]) -> tuple[str, SafetyField, bytes]:
    assert _zone_worker_args is not None
    maps, method, rom = _zone_worker_args
    if command["command"] == "zones":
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


def run_loop(
    config: SessionConfig,
    backend: Any,
    controller: SafetyController,
    log: SessionLog,
    maps: Any,
    stop_flag: threading.Event | None = None,
    on_tick: Callable[[float, TickResult | None], None] | None = None,
) -> SessionOutcome:
    """Run the session to its end. See the module docstring for the states and the safe state."""
    dt = config.dt
    hold = Hold(controller)
    deadline = DeadlineMonitor(dt, config.max_consecutive_misses, config.max_miss_fraction)
    telemetry = TelemetryPublisher(("127.0.0.1", config.telemetry_port) if config.telemetry_port else None,
                                   config.telemetry_rate_hz)  # fmt: skip
    commands = CommandReceiver(
        ("127.0.0.1", config.command_port) if config.command_port is not None else None, fd=config.command_fd
    )
    swapper = ZoneSwapper(maps, config.zone_method, config.rom())
    state, reason, safe, hold_until, zones_version = RUNNING, "", False, math.inf, 1
    ticks, t_s, t_first = 0, 0.0, None
    truth_every = max(1, round(config.rate_hz / 50.0))
    dq_max = getattr(controller.robot, "dq_max", None)
    dq_bound = None if dq_max is None else 2.0 * np.asarray(dq_max, dtype=float)  # rad/s: twice the rated speed
    schedule0 = time.perf_counter()

    def event(kind: str, why: str, detail: str = "") -> None:
        log.write("/events", t_s, {"kind": kind, "state": state, "reason": why, "detail": detail})

    def enter_hold(why: str, is_safe_state: bool, q: np.ndarray) -> None:
        nonlocal state, reason, safe, hold_until
        if state in (HOLDING, STOPPED):
            return
        state, reason, safe, hold_until = HOLDING, why, is_safe_state, t_s + config.hold_s
        hold.capture(q)
        event("safe_state" if is_safe_state else "mode", why, "holding, then stop")

    event("start", "session start", f"mode {config.mode}, scenario {config.scenario}")
    try:
        while state != STOPPED:
            tick_start = time.perf_counter()
            try:
                st = backend.read_state()
            except Exception as exc:
                reason, safe = f"backend lost: {exc!r}", True
                event("safe_state", reason)
                break
            t_s = float(st.t)
            t_first = t_s if t_first is None else t_first
            q, dq = np.asarray(st.q, dtype=float), np.asarray(st.dq, dtype=float)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq)) and math.isfinite(t_s)):
                reason, safe = "non-finite robot state", True
                event("safe_state", reason)
                _try_zero(backend)
                break
            if dq_bound is not None and (np.abs(dq) > dq_bound).any():
                # faster than the robot can move: the measurement is wrong, and no hold can be trusted on it
                reason, safe = f"robot state out of range: joint speeds {np.round(dq, 3).tolist()} rad/s", True
                event("safe_state", reason)
                _try_zero(backend)
                break
            for cmd in commands.poll():
                name = cmd["command"]
                event("command", name, str(cmd.get("threshold", "")) if name == "threshold" else "")
                if name == "pause" and state == RUNNING:
                    state = PAUSED
                    hold.capture(q)
                elif name == "resume" and state == PAUSED:
                    state = RUNNING
                    controller.field.reset()
                elif name == "stop":
                    enter_hold("operator stop", False, q)
                elif name in ("threshold", "zones"):
                    swapper.request(cmd)
            swapped = swapper.take()
            if swapped is not None:
                label, field, error, zones_json = swapped
                if field is None:
                    event("warning", f"zone swap refused ({label})", error)
                else:
                    controller.swap_field(field)
                    zones_version += 1
                    event("zones", label, f"zones version {zones_version}")
                    log.add_attachment(f"zones-v{zones_version}.json", "application/json", zones_json, t_s)
            if state == RUNNING and t_s - t_first >= config.duration_s:
                enter_hold("duration", False, q)
            result: TickResult | None = None
            try:
                if state == RUNNING:
                    result = controller.tick(q, dq)
                    tau = result.tau_cmd
                else:
                    tau = hold.tick(q, dq)
            except ControllerError as exc:
                if state == HOLDING:  # even the hold cannot be computed: zero extra torque, stop now
                    reason, safe = f"hold failed: {exc}", True
                    event("safe_state", reason)
                    _try_zero(backend)
                    break
                enter_hold(f"{type(exc).__name__}: {exc}", True, q)
                try:
                    tau = hold.tick(q, dq)
                except ControllerError as exc2:
                    reason = f"hold failed: {exc2}"
                    event("safe_state", reason)
                    _try_zero(backend)
                    break
            try:
                backend.send_command(tau)
            except Exception as exc:
                reason, safe = f"backend lost: {exc!r}", True
                event("safe_state", reason)
                break
            tick_us = (time.perf_counter() - tick_start) * 1e6  # state in -> command out
            tau_measured = np.asarray(getattr(st, "tau_measured", np.zeros(7)), dtype=float)
            if result is not None:
                log.write_tick(t_s, pack_tick(result, q, dq, tau_measured, zones_version))
                if telemetry.due(t_s):
                    telemetry.publish(t_s, telemetry_message(controller, t_s, state, result, zones_version, q))
            else:
                log.write("/joint_state", t_s, {"q": q.tolist(), "dq": dq.tolist(), "tau_cmd": tau.tolist(),
                                               "tau_measured": tau_measured.tolist()})  # fmt: skip
                if telemetry.due(t_s):  # paused or holding: the screens still see where the arm is
                    telemetry.publish(t_s, _hold_telemetry(controller, q, t_s, state, zones_version))
            truth = getattr(backend, "truth", None)
            if truth is not None and ticks % truth_every == 0:  # simulation ground truth, at about 50 Hz
                tr = truth()
                log.write("/patient/truth", t_s, {"alpha": list(map(float, tr["alpha_deg"])),
                                                  "tau_patient": list(map(float, tr["tau_patient_Nm"]))})  # fmt: skip
            if on_tick is not None:
                on_tick(t_s, result)
            ticks += 1
            if state == HOLDING and t_s >= hold_until:
                state = STOPPED
                break
            if stop_flag is not None and stop_flag.is_set():
                enter_hold("terminated (signal)", False, q)
            if not log.healthy:
                enter_hold("session log failed", True, q)
            log.kick()
            try:
                backend.step()
            except Exception as exc:
                reason, safe = f"backend lost: {exc!r}", True
                event("safe_state", reason)
                break
            late_s = 0.0
            if config.realtime:
                if ticks == 1:  # the schedule starts when the backend's clock does: at the first step
                    schedule0 = time.perf_counter() - dt
                late_s = max(0.0, time.perf_counter() - (schedule0 + ticks * dt))
                why = deadline.record(late_s)
                if why is not None and state == RUNNING:
                    enter_hold(why, True, q)
            log.write("/timing", t_s, {"tick_us": tick_us, "late_us": late_s * 1e6,
                                       "deadline_misses": deadline.misses})  # fmt: skip
    finally:
        telemetry.close()
        commands.close()
        swapper.close()
    event("stop", reason or "stopped")
    return SessionOutcome(reason, safe, ticks, deadline.misses, (t_s - t_first) if t_first is not None else 0.0)


def _hold_telemetry(
    controller: SafetyController, q: np.ndarray, t_s: float, state: str, zones_version: int
) -> dict[str, Any]:
    """The live message while paused or holding: the state and the arm's shoulder angles (no guidance)."""
    message: dict[str, Any] = {"t": t_s, "wall_ns": time.time_ns(), "state": state, "zones_version": zones_version,
                               "q": [float(v) for v in q]}  # fmt: skip
    try:
        R_act, _ = controller.robot.arm_pose(q)
        message["alpha"] = controller.shoulder.angles(R_act, pe_hint_deg=controller._pe_hint).tolist()
    except ControllerError:
        pass  # the hold goes on; the message just lacks the angles
    return message


def _try_zero(backend: Any) -> None:
    try:
        backend.send_command(np.zeros(7))
    except Exception:
        pass
