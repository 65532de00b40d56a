"""`cuffguard robot register`: the shoulder registration, a transparent session and the sphere fit of its elbow path.

The robot does not guide (mode transparent: it only carries the arm's weight); the therapist moves the patient's
arm through a few poses (up and down, to the front and to the side) for about 20 s. The fit
(controller.registration) gives the shoulder centre in the robot base frame and the upper-arm length, with its
residual and a verdict. `--accept-into PROFILE.json` writes the centre (and with --accept-length the length)
into that profile when the verdict is good; the file keeps its other fields and gains a `shoulder_registration`
record (when, the log, the figures, the previous values). On the MuJoCo stand-in the simulated patient sweeps
the arm (scenario `registration`); `--sim-offset` seats them away from the profile's shoulder, so that the fit
has something to find. `--from-log LOG` fits a registration that ran already, on any backend (on the robot:
`cuffguard session run --backend fri --mode transparent ...`), instead of running one.
"""

from __future__ import annotations

import argparse
import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from app.cli.common import UsageError, finite_float
from app.cli.session import load_profile
from controller.atomic_file import atomic_write
from controller.backends import SCENARIOS
from controller.control.config import PatientPlacement, SessionConfig

EXIT_GOOD, EXIT_NO_GOOD_FIT, EXIT_SAFE_STATE = 0, 1, 3


def _accept_target(path: Path) -> dict[str, Any]:
    """The profile file to write into, read and checked before the session runs."""
    try:
        profile = json.loads(path.read_text(encoding="utf-8"))
        PatientPlacement.from_profile(profile)
    except OSError as exc:
        raise UsageError(f"--accept-into {path}: {exc.strerror}") from exc
    except (ValueError, ValidationError) as exc:
        raise UsageError(f"--accept-into {path} is not a patient profile (patient.json): {exc}") from exc
    return profile


def accept_into(path: Path, profile: dict[str, Any], reg: dict[str, Any], log: Path, length: bool) -> dict[str, Any]:
    """Write the fit's centre (and length) into the profile file at `path` (atomic); the record written."""
    fit = reg["fit"]
    record = {
        "at": datetime.now(UTC).isoformat(),
        "log": str(log.resolve()),
        "centre_m": fit["centre_m"],
        "upper_arm_length_m": fit["radius_m"],
        "rms_m": fit["rms_m"],
        "uncertainty_m": fit["uncertainty_m"],
        "verdict": fit["verdict"],
        "previous_p_base_shoulder_m": profile["p_base_shoulder_m"],
        "previous_upper_arm_length_m": profile["upper_arm_length_m"],
        "upper_arm_length_accepted": length,
    }
    new = {**profile, "p_base_shoulder_m": [round(v, 5) for v in fit["centre_m"]], "shoulder_registration": record}
    if length:
        new["upper_arm_length_m"] = round(fit["radius_m"], 4)
    PatientPlacement.from_profile(new)  # still a valid placement (the length within the body-size bounds)
    text = (json.dumps(new, indent=2) + "\n").encode()
    atomic_write(path, lambda f: f.write(text))
    return record


def _run_stand_in(args: argparse.Namespace, profile: dict[str, Any], folder: Path) -> tuple[Path, Any, np.ndarray]:
    """Run the transparent session on the stand-in: (its log, its outcome, the simulated shoulder (3,) m)."""
    from controller.backends import MujocoBackend
    from controller.control.session import run_session

    name = str(profile.get("id", args.profile))
    log: Path = args.log or Path(f"registration-{name}-{datetime.now(UTC).strftime('%Y%m%dT%H%M%SZ')}.mcap")
    if log.exists():
        raise UsageError(f"{log} exists: a session log is never overwritten")
    try:
        config = SessionConfig.model_validate(
            {
                "patient": PatientPlacement.from_profile(profile, name=name),
                "maps_path": args.maps or folder / "strainmaps.npz",
                "threshold": profile.get("threshold_percent", 2.4),
                "mode": "transparent",
                "scenario": args.scenario,  # the MuJoCo stand-in's (read as its backend options)
                "seed": args.seed,
                "duration_s": args.duration,
                "rate_hz": args.rate,
                "realtime": not args.fast,
                "log_path": log,
            }
        )
    except ValidationError as exc:
        first = exc.errors()[0]
        raise UsageError(f"{'.'.join(map(str, first['loc']))}: {first['msg']}") from exc
    p = config.patient
    shoulder = np.array(p.p_base_shoulder_m) + np.array(args.sim_offset, dtype=float)
    backend = MujocoBackend(  # the simulated patient sits at the profile's shoulder + offset
        p.R_base_shoulder, shoulder, p.upper_arm_length_m, p.body_mass_kg, args.scenario, config.rate_hz,
        realtime=config.realtime, seed=args.seed,
    )  # fmt: skip
    if not args.quiet:
        print(f"registration: transparent session of {args.duration:g} s (the robot does not guide); log {log}")
    return log, run_session(config, backend=backend, handle_signals=True), shoulder


def cmd_robot_register(args: argparse.Namespace) -> int:
    from controller.control.log_reader import read_log, summarize
    from controller.control.registration_summary import describe

    profile, folder = load_profile(args.profile)
    target = _accept_target(args.accept_into) if args.accept_into is not None else None
    if args.accept_length and target is None:
        raise UsageError("--accept-length needs --accept-into PROFILE.json")
    simulated: np.ndarray | None = None
    if args.from_log is not None:  # a registration that ran already (any backend: cuffguard session run --mode ...)
        log = args.from_log
        summary = summarize(read_log(log))
        if "registration" not in summary:
            raise UsageError(f"{log} is no registration log: its session's mode is not transparent")
        safe, reason = bool(summary["safe_state_entries"]), summary["stop_reason"] or "(not closed)"
        ticks = summary["ticks"]
    else:
        log, outcome, simulated = _run_stand_in(args, profile, folder)
        summary = summarize(read_log(log))
        safe, reason, ticks = outcome.safe_state, outcome.reason, outcome.ticks
    reg = summary["registration"]
    if args.json:
        outcome_json = {"reason": reason, "safe_state": safe, "ticks": ticks, "log": str(log)}
        print(json.dumps({"outcome": outcome_json, "registration": reg}, indent=2))
    else:
        print(f"session {'of ' + str(log) + ' ' if args.from_log else ''}ended ({reason}"
              f"{', SAFE STATE' if safe else ''}), {ticks} ticks")  # fmt: skip
        print("\n".join(describe(reg)))
        if simulated is not None and np.any(args.sim_offset) and reg["fit"]:
            error = float(np.linalg.norm(np.array(reg["fit"]["centre_m"]) - simulated))
            print(f"  (stand-in: the simulated shoulder is at the profile's + {list(args.sim_offset)} m; the fit is "
                  f"{1000 * error:.2f} mm from it)")  # fmt: skip
    if safe:
        return EXIT_SAFE_STATE
    if reg["fit"] is None or reg["fit"]["verdict"] != "good":
        if target is not None:
            print(f"not accepted into {args.accept_into}: {'no fit' if reg['fit'] is None else 'the verdict is poor'}")
        return EXIT_NO_GOOD_FIT
    if target is not None:
        accept_into(args.accept_into, target, reg, log, args.accept_length)
        what = "shoulder centre and upper-arm length" if args.accept_length else "shoulder centre"
        print(f"accepted into {args.accept_into}: the {what} (previous values kept in its shoulder_registration)")
    return EXIT_GOOD


def add_register_command(robot_sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `robot register` in the `robot` group's subcommands."""
    reg = robot_sub.add_parser(
        "register",
        help="shoulder registration: a transparent session (no guidance) while the arm is moved through poses, "
        "then the sphere fit of the elbow path: the shoulder centre and upper-arm length (exit 0: a good fit, "
        "1: none or poor, 3: the safe state, 2: bad input)",
    )
    reg.add_argument("--profile", default="demo", help="a shipped profile name or a profile folder (default demo)")
    reg.add_argument("--duration", type=finite_float, default=20.0, help="session length, s (default 20)")
    reg.add_argument("--accept-into", type=Path, help="write the centre into this patient.json when the fit is good")
    reg.add_argument("--accept-length", action="store_true", help="with --accept-into: also the upper-arm length")
    reg.add_argument("--log", type=Path, help="the MCAP log (default registration-PROFILE-TIME.mcap, must not exist)")
    reg.add_argument(
        "--from-log",
        type=Path,
        metavar="LOG",
        help="run no session: fit this registration log (a session in mode transparent on any backend, e.g. "
        "`cuffguard session run --backend fri --mode transparent`); the session flags are then unused",
    )
    reg.add_argument("--maps", type=Path, help="strain-map file (default: the profile's strainmaps.npz)")
    reg.add_argument("--scenario", choices=SCENARIOS, default="registration",
                     help="the simulated patient (default registration: a therapist sweeping the arm)")  # fmt: skip
    reg.add_argument("--seed", type=int, default=0, help="seed of the simulated patient")
    reg.add_argument(
        "--sim-offset",
        type=finite_float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="stand-in: seat the simulated shoulder this far from the profile's, m (robot base frame)",
    )
    reg.add_argument("--rate", type=finite_float, default=500.0, help="control rate, Hz, 200..1000 (default 500)")
    reg.add_argument("--fast", action="store_true", help="simulate as fast as possible, not in real time")
    reg.add_argument("--json", action="store_true", help="print the outcome and the registration as JSON")
    reg.add_argument("--quiet", action="store_true", help="no start line")
    reg.set_defaults(func=cmd_robot_register)
