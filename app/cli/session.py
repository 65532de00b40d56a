"""`cuffguard session run`: one session as a control process in the foreground (scripts use these flags)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from tqdm import tqdm

from app.cli.common import UsageError, finite_float
from app.core.paths import profiles_dir
from controller.backends import SCENARIOS
from controller.control.backend_options import BACKEND_KINDS, FRI_DEFAULT_PORT, FriOptions, MujocoOptions
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.law import TickResult
from controller.control.modes import HELD_ANGLES, MODES
from controller.control.null_space import NullSpaceConfig
from controller.zones import ZONE_METHODS


def load_profile(name_or_path: str) -> tuple[dict[str, Any], Path]:
    """(patient.json as a dict, its folder): a shipped profile by name (e.g. demo) or a folder path."""
    folder = Path(name_or_path)
    if not folder.is_dir():
        folder = profiles_dir() / name_or_path
    patient = folder / "patient.json"
    if not patient.is_file():
        shipped = sorted(p.name for p in profiles_dir().iterdir() if (p / "patient.json").is_file())
        raise UsageError(f"no profile {name_or_path!r} (a folder with patient.json); shipped profiles: {shipped}")
    return json.loads(patient.read_text(encoding="utf-8")), folder


def backend_from_args(args: argparse.Namespace) -> MujocoOptions | FriOptions:
    """The backend options of the flags: --scenario and --seed for the stand-in, --fri-* for a robot over FRI."""
    if args.backend == "fri":
        if args.scenario is not None or args.seed is not None:
            raise UsageError("--scenario and --seed are for the mujoco backend (the simulated patient)")
        return FriOptions(
            port=FRI_DEFAULT_PORT if args.fri_port is None else args.fri_port,
            robot_host=args.robot_host,
            send_period_ms=args.send_period_ms,
            timeout_periods=args.fri_timeout_periods,
            connect_timeout_s=args.connect_timeout,
        )
    fri_flags = [f for f, v in (("--robot-host", args.robot_host), ("--fri-port", args.fri_port)) if v is not None]
    if fri_flags:
        raise UsageError(f"{', '.join(fri_flags)}: for the fri backend only")
    return MujocoOptions(scenario=args.scenario or "exp3", seed=args.seed or 0)


def joint_friction(text: str | None) -> NullSpaceConfig:
    """The null-space law with --joint-friction "B,F": the joints' viscous (Nm s/rad) and Coulomb (Nm) friction it
    cancels; None: the backend's default (SessionConfig: the stand-in's, or none towards a real robot)."""
    if text is None:
        return NullSpaceConfig()
    try:
        b, f = (float(x) for x in text.split(","))
    except ValueError:
        raise UsageError(f"--joint-friction must be B,F (Nm s/rad, Nm), e.g. 0.5,0.1; got {text!r}") from None
    if not (math.isfinite(b) and math.isfinite(f)):
        raise UsageError(f"--joint-friction must be finite numbers, got {text!r}")
    try:
        return NullSpaceConfig(friction_viscous_nm_s_rad=b, friction_coulomb_nm=f)
    except ValidationError as exc:
        raise UsageError(f"--joint-friction: {exc.errors()[0]['msg']}") from exc


def check_held_angles(args: argparse.Namespace) -> None:
    """UsageError naming the flag when --mode holds an angle (fixed_ar: AR; fixed_position: PE and SE) that is not
    given (SessionConfig's own check has no field to name: it is on the mode, not on one angle)."""
    missing = [f"--mode-{a}" for a in HELD_ANGLES.get(args.mode, ()) if getattr(args, f"mode_{a}") is None]
    if missing:
        held = " and ".join(a.upper() for a in HELD_ANGLES[args.mode])
        raise UsageError(
            f"--mode {args.mode} holds {held} at a set angle: give {' and '.join(missing)} (deg), "
            f"e.g. {' '.join(f'{flag} 30' for flag in missing)}"
        )


def config_from_args(args: argparse.Namespace) -> SessionConfig:
    check_held_angles(args)
    profile, folder = load_profile(args.profile)
    maps = args.maps or folder / "strainmaps.npz"
    threshold = args.threshold if args.threshold is not None else profile.get("threshold_percent", 2.4)
    fri = args.backend == "fri"
    try:
        return SessionConfig(
            patient=PatientPlacement.from_profile(profile, name=profile.get("id", args.profile)),
            maps_path=maps,
            threshold=threshold,
            zone_method=args.zones,
            mode=args.mode,
            mode_ar_deg=args.mode_ar,
            mode_pe_deg=args.mode_pe,
            mode_se_deg=args.mode_se,
            backend=backend_from_args(args),
            duration_s=args.duration,
            rate_hz=args.rate if args.rate is not None else (1000.0 / args.send_period_ms if fri else 500.0),
            realtime=not args.fast,
            log_path=args.log,
            telemetry_port=args.telemetry_port,
            command_port=args.command_port,
            foxglove_port=args.foxglove_port,
            null_space=joint_friction(args.joint_friction),
        )
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(map(str, first["loc"]))  # empty for a check on the whole config
        raise UsageError(f"{field}: {first['msg']}" if field else str(first["msg"])) from exc


def describe_duration(total_s: float, first_s: float | None, held_from_s: float | None) -> str:
    """The session's length as the run and the hold that ended it ("3.00 s, then a 1.00 s hold"; total_s counts
    both); just total_s when it ended without a hold (the backend lost, the state out of range)."""
    if first_s is None or held_from_s is None:
        return f"{total_s:.2f} s"
    guided_s = held_from_s - first_s
    return f"{guided_s:.2f} s, then a {total_s - guided_s:.2f} s hold"


def cmd_session_run(args: argparse.Namespace) -> int:
    from controller.control.session import run_session

    config = config_from_args(args)
    if config.log_path.exists():
        raise UsageError(f"{config.log_path} exists: a session log is never overwritten")
    if config.foxglove_port is not None:
        url = f"ws://127.0.0.1:{config.foxglove_port}"
        print(f"live in Foxglove: {url} (loopback only; docs/logs.md), in the web app: "
              f"https://app.foxglove.dev/?ds=foxglove-websocket&ds.url={url}", flush=True)  # fmt: skip
    desc = f"{config.backend.label}, {config.mode}"
    bar = tqdm(total=round(config.duration_s, 1), unit="s", desc=desc, disable=args.quiet)
    state = {"shown": 0.0, "ticks": 0, "unsafe": 0}
    # when the arm was last guided: the ticks after it (no result) are the hold that ends every session (the arm
    # held with high damping for hold_s, or paused), which the outcome's duration counts too
    timeline: dict[str, float | None] = {"first_s": None, "held_from_s": None}

    def on_tick(t_s: float, result: TickResult | None) -> None:
        if timeline["first_s"] is None:
            timeline["first_s"] = t_s
        if result is None:
            timeline["held_from_s"] = t_s if timeline["held_from_s"] is None else timeline["held_from_s"]
        else:
            timeline["held_from_s"] = None
        state["ticks"] += 1
        state["unsafe"] += bool(result is not None and result.safety.unsafe)
        shown_s = round(min(t_s, config.duration_s), 1)
        if shown_s - state["shown"] >= 0.5:
            bar.update(round(shown_s - state["shown"], 1))
            bar.set_postfix(unsafe=f"{100 * state['unsafe'] / state['ticks']:.0f}%")
            state["shown"] = shown_s

    try:
        outcome = run_session(config, on_tick=on_tick, handle_signals=True)
    finally:
        bar.close()
    print(
        f"session ended ({outcome.reason}{', SAFE STATE' if outcome.safe_state else ''}): {outcome.ticks} ticks, "
        f"{describe_duration(outcome.duration_s, timeline['first_s'], timeline['held_from_s'])}, "
        f"{outcome.deadline_misses} deadline misses; log {config.log_path}"
    )
    return 3 if outcome.safe_state else 0


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the `session` group."""
    session = sub.add_parser("session", help="control sessions")
    session_sub = session.add_subparsers(dest="session_command", required=True, metavar="SUBCOMMAND")
    run = session_sub.add_parser(
        "run",
        help="run one session in the foreground (exit 0: ended normally, 3: ended in the safe state, 2: bad input)",
    )
    run.add_argument(
        "--backend",
        choices=BACKEND_KINDS,
        default="mujoco",
        help="robot backend: mujoco (the stand-in, default) or fri (a KUKA LBR iiwa over FRI, docs/robot.md)",
    )
    run.add_argument("--profile", default="demo", help="a shipped profile name or a profile folder (default demo)")
    run.add_argument("--maps", type=Path, help="strain-map file (default: the profile's strainmaps.npz)")
    run.add_argument("--scenario", choices=SCENARIOS, help="mujoco: the simulated patient (default exp3)")
    run.add_argument("--mode", choices=MODES, default="free", help="exercise mode (default free)")
    run.add_argument("--mode-ar", type=finite_float, help="held AR (deg) for fixed_ar")
    run.add_argument("--mode-pe", type=finite_float, help="held PE (deg) for fixed_position")
    run.add_argument("--mode-se", type=finite_float, help="held SE (deg) for fixed_position")
    run.add_argument("--threshold", type=finite_float, help="strain threshold, percent (default: the profile's)")
    run.add_argument("--zones", choices=ZONE_METHODS, default="mvee", help="zone method (default mvee)")
    hold_s = SessionConfig.model_fields["hold_s"].default
    run.add_argument(
        "--duration",
        type=finite_float,
        default=30.0,
        help=f"session length, s (default 30); then the arm is held for {hold_s:g} s and the session ends",
    )
    run.add_argument(
        "--rate", type=finite_float, help="control rate, Hz, 200..1000 (default 500; fri: 1000 / the send period)"
    )
    run.add_argument("--log", type=Path, required=True, help="the MCAP session log to write (must not exist)")
    run.add_argument("--fast", action="store_true", help="simulate as fast as possible, not in real time")
    run.add_argument("--seed", type=int, help="mujoco: seed of the simulated patient (default 0)")
    run.add_argument(
        "--fri-port",
        type=int,
        help=f"fri: the UDP port the client listens on, on all interfaces (default {FRI_DEFAULT_PORT})",
    )
    run.add_argument("--robot-host", help="fri: accept datagrams from this robot host only (default: any sender)")
    run.add_argument(
        "--send-period-ms",
        type=int,
        default=2,
        help="fri: the send period the robot application is set to, ms, 1..5 (default 2: 500 Hz)",
    )
    run.add_argument(
        "--fri-timeout-periods",
        type=int,
        default=5,
        help="fri: no message for this many send periods is a fault (the safe state), 2..100 (default 5)",
    )
    run.add_argument(
        "--connect-timeout",
        type=finite_float,
        default=30.0,
        help="fri: seconds to wait for the robot to start commanding (default 30)",
    )
    run.add_argument(
        "--joint-friction",
        metavar="B,F",
        help="the robot's joint friction the null-space law cancels: viscous Nm s/rad, Coulomb Nm (default: the "
        "stand-in's 0.5,0.1 on mujoco; 0,0 on fri until identified on the robot, docs/robot.md; the FRI emulator's "
        "joints are the stand-in's)",
    )
    # both authenticated with the session key in CUFFGUARD_SESSION_KEY (controller.control.channel, docs/security.md)
    run.add_argument(
        "--telemetry-port",
        type=int,
        help="send live telemetry as UDP to 127.0.0.1:PORT (needs CUFFGUARD_SESSION_KEY, 64 hex digits)",
    )
    run.add_argument(
        "--command-port",
        type=int,
        help="take pause/resume/stop/threshold as UDP on 127.0.0.1:PORT (needs CUFFGUARD_SESSION_KEY)",
    )
    run.add_argument(
        "--foxglove-port",
        type=int,
        metavar="PORT",
        help="serve the session live to Foxglove (its WebSocket protocol, the log's topics and schemas) on "
        "127.0.0.1:PORT only, from the log writer (default: off; docs/logs.md)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_session_run)
