"""Build a session from its SessionConfig and run it: the maps, zones and safety field, the shoulder frame, the
robot model, the backend, the control law, the command guard and the session log; then the loop
(controller.control.loop). SIGTERM and SIGINT end the session through its hold, and the log is closed.
"""

from __future__ import annotations

import gc
import hashlib
import importlib.metadata
import json
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, assert_never

import numpy as np

from controller.arm import arm_gravity_wrench, arm_segments
from controller.backends import Backend
from controller.control.backend_options import FriOptions, MujocoOptions
from controller.control.channel import KEY_ENV, ChannelError, take_key_from_environment
from controller.control.config import SessionConfig
from controller.control.guard import CommandGuard
from controller.control.joint_stops import JointStops
from controller.control.law import SafetyController, TickResult
from controller.control.log_scene import scene_attachments, scene_for_session
from controller.control.loop import SessionOutcome, run_loop, takes_commands
from controller.control.null_space import NullSpaceController
from controller.control.records import TickMessageBuilder
from controller.control.scheduling import enter_realtime, leave_realtime
from controller.control.session_log import SessionLog, SessionLogError
from controller.control.strain_probe import StrainProbe
from controller.control.zone_swap import ZoneSwapper, make_field
from controller.impedance import ImpedanceLaw, StiffnessProfile, WrenchLimits
from controller.maps import StrainMapSet
from controller.shoulder import ShoulderFrame

ZONE_HELPER_START_S = 30.0  # s, the longest a session waits for its zone helper before the robot (then goes on)


def software_version() -> str:
    try:
        return importlib.metadata.version("cuffguard")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def make_backend(config: SessionConfig, stop: threading.Event | None = None) -> Backend:
    """The backend the config's options name: the MuJoCo stand-in, or a robot over FRI (the client starts
    listening; the robot's first messages are waited for in the backend's first read_state, which `stop` ends)."""
    options = config.backend
    match options:
        case FriOptions():
            from controller.backends.fri import FriBackend

            return FriBackend(
                options.port,
                options.robot_host,
                send_period_ms=options.send_period_ms,
                receive_multiplier=options.receive_multiplier,
                timeout_s=options.timeout_s,
                connect_timeout_s=options.connect_timeout_s,
                stop=stop,
            )
        case MujocoOptions():
            from controller.backends.mujoco_backend import MujocoBackend

            p = config.patient
            return MujocoBackend(
                R_base_shoulder=np.array(p.R_base_shoulder),
                p_base_shoulder=np.array(p.p_base_shoulder_m),
                upper_arm_length_m=p.upper_arm_length_m,
                body_mass_kg=p.body_mass_kg,
                scenario=options.scenario,
                rate_hz=config.rate_hz,
                realtime=config.realtime,
                seed=options.seed,
            )
        case _:
            assert_never(options)


def build_controller(config: SessionConfig, maps: StrainMapSet, robot: Any) -> SafetyController:
    p = config.patient
    segments = arm_segments(p.body_mass_kg, p.upper_arm_length_m)
    impedance = ImpedanceLaw(
        high=StiffnessProfile(config.k_high_pos, config.k_high_rot),
        low=StiffnessProfile(config.k_low_pos, config.k_low_rot),
        limits=WrenchLimits(config.force_max_n, config.moment_max_nm),
    )
    tau_rated = np.asarray(robot.tau_max, dtype=float)
    guard = CommandGuard(tau_rated, config.torque_limit_fraction * tau_rated, config.dtau_max_nm_s, config.dt)
    return SafetyController(
        robot=robot,
        shoulder=ShoulderFrame(np.array(p.R_base_shoulder), np.array(p.p_base_shoulder_m), p.upper_arm_length_m),
        field=make_field(maps, config.threshold, config.zone_method, config.rom()),
        probe=StrainProbe(maps),
        impedance=impedance,
        guard=guard,
        mode=config.exercise_mode(),
        dt=config.dt,
        arm_gravity=lambda R, pos: arm_gravity_wrench(R, pos, segments),
        offset_rate_deg_s=config.offset_rate_deg_s,
        null_space=NullSpaceController(robot, config.null_space, config.dt) if config.null_space.enabled else None,
        joint_stops=(
            JointStops(robot.q_lower, robot.q_upper, tau_rated, config.joint_stops, config.dt)
            if config.joint_stops.enabled
            else None
        ),
    )


def run_session(
    config: SessionConfig,
    backend: Backend | None = None,
    on_tick: Callable[[float, TickResult | None], None] | None = None,
    handle_signals: bool = False,
    key: bytes | None = None,
) -> SessionOutcome:
    """Run one session to its end and close its log. Raises before the loop starts on bad inputs (a missing
    maps file, a log that exists, zones with no safe pose, a command or telemetry port without a session key);
    never leaves a log open. `key`: the session key of its commands and telemetry (controller.control.channel);
    None: taken from the environment (KEY_ENV, removed from it), if there."""
    from controller.robot.model import RobotModel

    if key is None:
        key = take_key_from_environment()
    if key is None and (config.command_port is not None or config.command_fd is not None or config.telemetry_port):
        raise ChannelError(f"commands and telemetry need the session key: set {KEY_ENV} (docs/security.md)")

    maps = StrainMapSet.load(config.maps_path)
    maps_hash = hashlib.sha256(config.maps_path.read_bytes()).hexdigest()
    controller = build_controller(config, maps, RobotModel())
    stop_flag = threading.Event()  # set by SIGTERM and SIGINT (handle_signals); also ends a wait for the robot
    swapper = ZoneSwapper(maps, config.zone_method, config.rom())
    if takes_commands(config):
        swapper.warm()  # its spawn overlaps the rest of the start-up; waited for before the first tick, below
    try:
        backend = make_backend(config, stop_flag) if backend is None else backend
    except BaseException:
        swapper.close()
        raise
    previous: dict[signal.Signals, Any] = {}
    if handle_signals:
        for sig in (signal.SIGTERM, signal.SIGINT):
            previous[sig] = signal.signal(sig, lambda *_: stop_flag.set())
    start_ns = time.time_ns()
    metadata = {
        "profile": config.patient.name,
        "scenario": config.backend.scenario if isinstance(config.backend, MujocoOptions) else "",
        "mode": config.mode,
        "threshold": json.dumps(config.threshold),
        "zone_method": config.zone_method,
        "maps_path": str(config.maps_path.resolve()),
        "maps_sha256": maps_hash,
        "rate_hz": str(config.rate_hz),
        "backend": config.backend.kind,
        "backend_options": config.backend.model_dump_json(),
        "software_version": software_version(),
        "start_ns": str(start_ns),
        "tendons": json.dumps(list(maps.tendons)),
    }
    attachments = {
        "config.json": ("application/json", config.model_dump_json(indent=2).encode()),
        "zones-v1.json": ("application/json", controller.field.zones.to_json().encode()),
        **scene_attachments(),
    }
    # Threads that remain in this process (the zone helper's result handler, tqdm's monitor) hand the GIL
    # back every 0.2 ms instead of 5 ms, so the loop never waits long behind them.
    switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(0.0002)
    try:
        builder = TickMessageBuilder(controller.probe, controller.shoulder)
        scene = scene_for_session(controller.shoulder, maps, controller.field.zones)
        log = SessionLog(config.log_path, metadata, attachments, start_ns=start_ns, builder=builder, scene=scene,
                         live_port=config.foxglove_port)  # fmt: skip
        # No cyclic garbage collection during the loop: a full collection over the maps, zones and models can
        # stall a tick for tens of ms, and the loop's own objects are freed by reference counting.
        gc.collect()
        gc.freeze()
        gc_was_enabled = gc.isenabled()
        gc.disable()
        if takes_commands(config):
            # the zone helper up before the first tick (ZoneSwapper.wait_warm: its start stalled the first ticks)
            swapper.wait_warm(ZONE_HELPER_START_S)
        scheduling = enter_realtime(config.realtime_priority) if config.realtime else "normal (simulated)"
        log.write("/events", 0.0, {"kind": "scheduling", "state": "running", "reason": scheduling, "detail": ""})
        try:
            outcome = run_loop(
                config, backend, controller, log, maps, stop_flag=stop_flag, on_tick=on_tick, key=key, swapper=swapper
            )
        finally:
            leave_realtime()
            if gc_was_enabled:
                gc.enable()
            gc.unfreeze()
            try:
                log.close()
                log_error = ""
            except SessionLogError as exc:  # the robot is already held and stopped: report, do not raise
                log_error = str(exc)
        if log_error:
            outcome = outcome._replace(reason=f"{outcome.reason}; {log_error}", safe_state=True)
        return outcome
    finally:
        sys.setswitchinterval(switch_interval)
        swapper.close()  # run_loop closes it; here too if the session ended before its loop
        backend.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
