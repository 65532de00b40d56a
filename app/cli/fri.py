"""`cuffguard fri emulate`: the robot side of FRI over UDP, backed by the MuJoCo stand-in, with faults."""

from __future__ import annotations

import argparse
import json
import signal

from app.cli.common import UsageError, finite_float
from app.cli.session import load_profile
from controller.backends import SCENARIOS
from controller.backends.fri.emulator_faults import EmulatorFaults
from controller.backends.fri.emulator_policy import MAX_PERIOD_MS, MIN_PERIOD_MS

DEFAULT_SEND_PERIOD_MS = 2  # as FriOptions.send_period_ms: the client expects what the robot is set to


def host_port(text: str) -> tuple[str, int]:
    """argparse type: HOST:PORT."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not HOST:PORT (e.g. 127.0.0.1:30200)")
    return host, int(port)


def cmd_fri_emulate(args: argparse.Namespace) -> int:
    from controller.backends import MujocoBackend
    from controller.backends.fri.emulator import FriEmulator

    profile, _ = load_profile(args.profile)
    period = args.send_period_ms
    if not MIN_PERIOD_MS <= period <= MAX_PERIOD_MS:
        raise UsageError(f"--send-period-ms must be {MIN_PERIOD_MS}..{MAX_PERIOD_MS}, got {period}")
    if args.duration <= 0:
        raise UsageError(f"--duration must be > 0 s, got {args.duration:g}")
    try:
        faults = EmulatorFaults(
            loss_percent=args.loss,
            delay_ms=args.delay_ms,
            jitter_ms=args.jitter_ms,
            reorder_percent=args.reorder,
            duplicate_percent=args.duplicate,
            cut_at_s=args.cut_at,
            quality_drop_at_s=args.quality_drop_at,
            wrong_id_at_s=args.wrong_id_at,
            garbage_at_s=args.garbage_at,
            idle_at_s=args.idle_at,
            safety_stop_at_s=args.safety_stop_at,
            seed=args.fault_seed,
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    backend = MujocoBackend.from_profile(profile, args.scenario, 1000.0 / period, seed=args.seed)
    emulator = FriEmulator(backend, args.client, period, faults, bind_host=args.bind, monitor_only=args.monitor_only)
    # Ctrl-C (SIGINT) ends the run with its report. A process started with SIGINT ignored (a background job of a
    # non-interactive shell, nohup) inherits that and Python installs no handler: the emulator then ran its whole
    # duration (found: every FRI session test of a test run started with nohup timed out waiting for it)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        if not args.json:
            host, port = emulator.address
            print(f"FRI emulator on {host or '0.0.0.0'}:{port} -> client {args.client[0]}:{args.client[1]}", flush=True)
        report = emulator.run(args.duration)
    finally:
        emulator.close()
    print(json.dumps(report.as_dict(), indent=2) if args.json else "\n".join(report.lines()))
    return 0


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the `fri` group."""
    fri = sub.add_parser("fri", help="the KUKA FRI robot emulator")
    fri_sub = fri.add_subparsers(dest="fri_command", required=True, metavar="SUBCOMMAND")
    em = fri_sub.add_parser(
        "emulate",
        help="the robot side of FRI over UDP (the MuJoCo stand-in and a simulated patient), with faults; "
        "its session-state policy: docs/robot.md, 'The FRI emulator'",
    )
    em.add_argument("--client", type=host_port, required=True, help="the FRI client's HOST:PORT (it listens there)")
    em.add_argument("--duration", type=finite_float, required=True, help="how long to emulate, s (real time)")
    em.add_argument("--scenario", choices=SCENARIOS, default="exp3", help="simulated patient (default exp3)")
    em.add_argument(
        "--send-period-ms",
        type=int,
        default=DEFAULT_SEND_PERIOD_MS,
        help=f"monitoring message period, ms, {MIN_PERIOD_MS}..{MAX_PERIOD_MS} (default {DEFAULT_SEND_PERIOD_MS})",
    )
    em.add_argument("--profile", default="demo", help="a shipped profile name or a profile folder (default demo)")
    em.add_argument("--seed", type=int, default=0, help="seed of the simulated patient")
    em.add_argument("--bind", default="", help="the emulator's own address (default all; its port is a free one)")
    em.add_argument("--monitor-only", action="store_true", help="the robot application never starts commanding")
    em.add_argument("--json", action="store_true", help="print the report as JSON")
    faults = em.add_argument_group("faults (link faults act on the robot's monitoring messages)")
    faults.add_argument("--loss", type=finite_float, default=0.0, metavar="PCT", help="datagram loss, percent")
    faults.add_argument("--delay-ms", type=finite_float, default=0.0, help="every datagram this late, ms")
    faults.add_argument("--jitter-ms", type=finite_float, default=0.0, help="plus a uniform 0..J ms")
    faults.add_argument(
        "--reorder", type=finite_float, nargs="?", const=5.0, default=0.0, metavar="PCT",
        help="hold a datagram back behind the next one, percent (default 5 when given)",
    )  # fmt: skip
    faults.add_argument(
        "--duplicate", type=finite_float, nargs="?", const=5.0, default=0.0, metavar="PCT",
        help="send a datagram twice, percent (default 5 when given)",
    )  # fmt: skip
    faults.add_argument("--cut-at", type=finite_float, metavar="S", help="cut the link both ways at S s")
    faults.add_argument("--quality-drop-at", type=finite_float, metavar="S", help="report POOR quality from S s")
    faults.add_argument("--wrong-id-at", type=finite_float, metavar="S", help="one message with a wrong identifier")
    faults.add_argument("--garbage-at", type=finite_float, metavar="S", help="one datagram of random bytes at S s")
    faults.add_argument("--idle-at", type=finite_float, metavar="S", help="robot-side stop: IDLE from S s")
    faults.add_argument("--safety-stop-at", type=finite_float, metavar="S", help="a safety stop (STOP 1) at S s")
    faults.add_argument("--fault-seed", type=int, default=0, help="seed of the random faults")
    em.set_defaults(func=cmd_fri_emulate)
