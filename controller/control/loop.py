"""The session loop: one control process per session and robot, around a backend.

States (LoopState): running (the control law), paused (hold), holding (the safe state, or the end of a
session), stopped. Every tick: read the state, poll commands (controller.control.commands; authenticated with the
session key, controller.control.channel: refused datagrams are counted, in the telemetry's commands_rejected and
a warning event at most once a second, and never applied), compute the command
in the current state, send it, log the tick, publish telemetry when due, take a finished zone swap
(controller.control.zone_swap), advance the backend, check the deadline (controller.control.safe_state).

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
import threading
import time
from collections.abc import Callable
from enum import StrEnum
from typing import Any, NamedTuple

import numpy as np

from controller.backends import Backend, RobotLink, SimulationTruth
from controller.control.commands import ZONE_COMMANDS, Command
from controller.control.config import SessionConfig
from controller.control.law import SafetyController, TickResult
from controller.control.records import pack_tick, telemetry_message
from controller.control.safe_state import DeadlineMonitor, Hold
from controller.control.session_log import SessionLog
from controller.control.telemetry import CommandReceiver, TelemetryPublisher
from controller.control.zone_swap import ZoneSwapper
from controller.errors import ControllerError
from controller.robot import DQ_MAX


class LoopState(StrEnum):
    """The loop's state; its value is what the log's events and the telemetry say ("state")."""

    RUNNING = "running"  # the control law
    PAUSED = "paused"  # the hold, until resumed
    HOLDING = "holding"  # the hold, then stopped (the safe state, an operator stop, the end of the session)
    STOPPED = "stopped"


class SessionOutcome(NamedTuple):
    """How a session ended: reason ("duration", "operator stop", or a safe-state reason), ticks, misses."""

    reason: str
    safe_state: bool
    ticks: int
    deadline_misses: int
    duration_s: float


def takes_commands(config: SessionConfig) -> bool:
    """Whether the session listens for commands (a threshold change may come, so its zone helper is needed)."""
    return config.command_port is not None or config.command_fd is not None


def run_loop(
    config: SessionConfig,
    backend: Backend,
    controller: SafetyController,
    log: SessionLog,
    maps: Any,
    stop_flag: threading.Event | None = None,
    on_tick: Callable[[float, TickResult | None], None] | None = None,
    key: bytes | None = None,
    swapper: ZoneSwapper | None = None,
) -> SessionOutcome:
    """Run the session to its end. See the module docstring for the states and the safe state. `key`: the
    session key that authenticates commands and telemetry (needed when the config has a port for either).
    `swapper`: the session's zone helper, already started (run_session starts it before the robot); None: one
    is made here, and started in the background if the session takes commands. Closed at the end either way."""
    dt = config.dt
    hold = Hold(controller)
    deadline = DeadlineMonitor(dt, config.max_consecutive_misses, config.max_miss_fraction)
    telemetry = TelemetryPublisher(("127.0.0.1", config.telemetry_port) if config.telemetry_port else None,
                                   config.telemetry_rate_hz, key=key)  # fmt: skip
    commands = CommandReceiver(
        ("127.0.0.1", config.command_port) if config.command_port is not None else None,
        fd=config.command_fd,
        key=key,
    )
    rejected_logged, rejected_logged_s = 0, -math.inf
    if swapper is None:
        swapper = ZoneSwapper(maps, config.zone_method, config.rom())
        if takes_commands(config):
            swapper.warm()  # commands can come: the first threshold change should not wait for the helper to start
    state: LoopState = LoopState.RUNNING
    reason, safe, hold_until, zones_version = "", False, math.inf, 1
    ticks, t_s, t_first = 0, 0.0, None
    truth_every = max(1, round(config.rate_hz / 50.0))
    dq_bound = 2.0 * np.asarray(DQ_MAX, dtype=float)  # rad/s: twice the rated speed (the datasheet's)
    schedule0 = time.perf_counter()
    truth = backend.truth if isinstance(backend, SimulationTruth) else None  # simulation ground truth, to log
    link = backend if isinstance(backend, RobotLink) else None  # a real robot's clock and link (FRI)
    link_states: tuple[str, str, str] | None = None

    def event(kind: str, why: str, detail: str = "") -> None:
        log.write("/events", t_s, {"kind": kind, "state": state.value, "reason": why, "detail": detail})

    def publish(message: dict[str, Any]) -> None:
        message["commands_rejected"] = commands.rejected  # refused command datagrams, so far
        message["command_counter"] = commands.last_counter  # of the last command taken (the server goes on above)
        telemetry.publish(t_s, message)

    def enter_hold(why: str, is_safe_state: bool, q: np.ndarray) -> None:
        nonlocal state, reason, safe, hold_until
        if state in (LoopState.HOLDING, LoopState.STOPPED):
            return
        state, reason, safe, hold_until = LoopState.HOLDING, why, is_safe_state, t_s + config.hold_s
        hold.capture(q)
        event("safe_state" if is_safe_state else "mode", why, "holding, then stop")

    event("start", "session start", f"mode {config.mode}, {config.backend.label}")
    try:
        while state != LoopState.STOPPED:
            tick_start = time.perf_counter()
            try:
                st = backend.read_state()
            except Exception as exc:
                reason, safe = _lost(exc), True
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
            if (np.abs(dq) > dq_bound).any():
                # faster than the robot can move: the measurement is wrong, and no hold can be trusted on it
                reason, safe = f"robot state out of range: joint speeds {np.round(dq, 3).tolist()} rad/s", True
                event("safe_state", reason)
                _try_zero(backend)
                break
            for cmd in commands.poll():  # authenticated and checked (controller.control.channel, .commands)
                name = Command(cmd["command"])  # the receiver passes only known commands
                event("command", name.value, str(cmd.get("threshold", "")) if name == Command.THRESHOLD else "")
                if name == Command.PAUSE and state == LoopState.RUNNING:
                    state = LoopState.PAUSED
                    hold.capture(q)
                elif name == Command.RESUME and state == LoopState.PAUSED:
                    state = LoopState.RUNNING
                    controller.field.reset()
                elif name == Command.STOP:
                    enter_hold("operator stop", False, q)
                elif name in ZONE_COMMANDS:
                    swapper.request(cmd)
            if commands.rejected != rejected_logged and t_s - rejected_logged_s >= 1.0:
                assert commands.opener is not None
                counts = ", ".join(f"{k} {v}" for k, v in sorted(commands.opener.rejected.items()))
                event("warning", "command datagrams rejected", f"{commands.rejected} so far: {counts}")
                rejected_logged, rejected_logged_s = commands.rejected, t_s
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
            if state == LoopState.RUNNING and t_s - t_first >= config.duration_s:
                enter_hold("duration", False, q)
            result: TickResult | None = None
            try:
                if state == LoopState.RUNNING:
                    result = controller.tick(q, dq)
                    tau = result.tau_cmd
                else:
                    tau = hold.tick(q, dq)
            except ControllerError as exc:
                if state == LoopState.HOLDING:  # even the hold cannot be computed: zero extra torque, stop now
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
                reason, safe = _lost(exc), True
                event("safe_state", reason)
                break
            tick_us = (time.perf_counter() - tick_start) * 1e6  # state in -> command out
            tau_measured = np.asarray(st.tau_measured, dtype=float)
            if result is not None:
                log.write_tick(t_s, pack_tick(result, q, dq, tau_measured, zones_version))
                if telemetry.due(t_s):
                    publish(telemetry_message(controller, t_s, state.value, result, zones_version, q))
            else:
                log.write("/joint_state", t_s, {"q": q.tolist(), "dq": dq.tolist(), "tau_cmd": tau.tolist(),
                                               "tau_measured": tau_measured.tolist()})  # fmt: skip
                if telemetry.due(t_s):  # paused or holding: the screens still see where the arm is
                    publish(_hold_telemetry(controller, q, t_s, state.value, zones_version))
            if truth is not None and ticks % truth_every == 0:  # simulation ground truth, at about 50 Hz
                tr = truth()
                log.write("/patient/truth", t_s, {"alpha": list(map(float, tr["alpha_deg"])),
                                                  "tau_patient": list(map(float, tr["tau_patient_Nm"]))})  # fmt: skip
            if link is not None:  # the robot link: about 50 Hz, and at once when one of its states changes
                status = link.link_status()
                states = (status["session_state"], status["quality"], status["safety_state"])
                if states != link_states or ticks % truth_every == 0:
                    log.write("/robot/link", t_s, status)
                    link_states = states
            if on_tick is not None:
                on_tick(t_s, result)
            ticks += 1
            if state == LoopState.HOLDING and t_s >= hold_until:
                state = LoopState.STOPPED
                break
            if stop_flag is not None and stop_flag.is_set():
                enter_hold("terminated (signal)", False, q)
            if not log.healthy:
                enter_hold(f"session log failed: {log.failure}", True, q)
            log.kick()
            try:
                backend.step()
            except Exception as exc:
                reason, safe = _lost(exc), True
                event("safe_state", reason)
                break
            late_s = 0.0
            if link is not None:  # paced by the robot: late is the last answer against its message's arrival
                late_s = link.answer_late_s()
            elif config.realtime:
                if ticks == 1:  # the schedule starts when the backend's clock does: at the first step
                    schedule0 = time.perf_counter() - dt
                late_s = max(0.0, time.perf_counter() - (schedule0 + ticks * dt))
            if link is not None or config.realtime:
                why = deadline.record(late_s)
                if why is not None and state == LoopState.RUNNING:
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


def _lost(exc: Exception) -> str:
    """The reason for a backend that failed: its own message for a deliberate error (a FRI fault says which),
    the exception's repr for anything else."""
    return f"backend lost: {exc}" if isinstance(exc, ControllerError) else f"backend lost: {exc!r}"


def _try_zero(backend: Backend) -> None:
    try:
        backend.send_command(np.zeros(7))
    except Exception:
        pass
