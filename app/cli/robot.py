"""`cuffguard robot check`: listen to the robot as the FRI client does, monitor only, and say what arrives.

For the engineer at the robot, before a first session. It answers monitoring messages in the MONITORING
states only (the robot judges the connection quality from those answers) with the position the robot
commanded, and never commands: in a COMMANDING state it does not answer.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from app.cli.common import UsageError, finite_float
from app.cli.registration import add_register_command
from controller.backends.fri.client import DEFAULT_PORT, FriClient
from controller.backends.fri.errors import FriFault
from controller.backends.fri.protocol import COMMANDING_STATES, MONITORING_STATES, MonitoringMessage

POLL_S = 0.05  # receive() slices while waiting, s


def _describe(msg: MonitoringMessage) -> list[str]:
    def name(value: object) -> str:
        return getattr(value, "name", "not sent")

    q_deg = ", ".join(f"{v:.2f}" for v in np.degrees(msg.measured_q_rad))
    return [
        f"  session state {msg.session_state.name}, quality {msg.quality.name}",
        f"  send period {msg.send_period_ms if msg.send_period_ms is not None else 'not sent'} ms, "
        f"receive multiplier {msg.receive_multiplier if msg.receive_multiplier is not None else 'not sent'}",
        f"  safety state {name(msg.safety_state)}, operation mode {name(msg.operation_mode)}, "
        f"control mode {name(msg.control_mode)}, client command mode {name(msg.client_command_mode)}",
        f"  drives {', '.join(d.name for d in msg.drive_states) or 'not sent'}",
        f"  joint positions (deg) [{q_deg}]",
        f"  external torques (Nm) [{', '.join(f'{v:.2f}' for v in msg.external_torque_nm)}]",
    ]


def _nothing_arrived(client: FriClient, port: int, robot_host: str | None, timeout_s: float) -> list[str]:
    lines = [f"no FRI monitoring message on UDP port {port} within {timeout_s:g} s."]
    stats = client.stats
    if stats.foreign:
        hosts = ", ".join(sorted(stats.foreign_hosts))
        lines.append(
            f"  {stats.foreign} datagrams came from {hosts}, not from --robot-host {robot_host}: is that the robot?"
        )
    if stats.undecodable:
        lines.append(f"  {stats.undecodable} datagrams were not FRI monitoring messages.")
    lines += [
        "  Check: the robot application is running and has opened its FRI session (Sunrise: FRI configuration",
        "  with this machine's IP address as the client, and this port); this machine's interface to the robot",
        "  is up and addressed (ping the controller); no firewall drops UDP on this port; nothing else is",
        "  bound to it.",
    ]
    return lines


def cmd_robot_check(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(f"--timeout must be > 0 s, got {args.timeout:g}")
    if not (math.isfinite(args.watch) and args.watch >= 0):
        raise UsageError(f"--watch must be >= 0 s, got {args.watch:g}")
    with FriClient(port=args.fri_port, robot_host=args.robot_host, timeout_s=POLL_S, max_lost=1000) as client:
        print(f"listening on UDP port {client.port} (robot: {args.robot_host or 'any host'}); monitor only", flush=True)
        start = time.monotonic()
        first: MonitoringMessage | None = None
        first_at = start
        commanding_seen = False
        try:
            while True:
                now = time.monotonic()
                limit = start + args.timeout if first is None else first_at + args.watch
                if now >= limit:
                    break
                try:
                    msg = client.receive(timeout_s=min(POLL_S, limit - now))
                except FriFault as exc:
                    if exc.reason == "timeout":
                        continue
                    raise
                if first is None:
                    first, first_at = msg, time.monotonic()
                    src = client.peer
                    print(f"first monitoring message from {src[0]}:{src[1]}" if src else "first monitoring message")
                if msg.session_state in MONITORING_STATES:
                    client.answer()  # the commanded position: never a command of its own
                commanding_seen |= msg.session_state in COMMANDING_STATES
        except FriFault as exc:
            print(f"FAULT ({exc.reason}): {exc}")
            return 1
        if first is None or client.last is None:
            print("\n".join(_nothing_arrived(client, args.fri_port, args.robot_host, args.timeout)))
            return 1
        s = client.stats
        print(f"{s.received} monitoring messages in {args.watch:g} s; answered {s.answers} (MONITORING states only)")
        print(f"  lost {s.lost}, duplicates {s.duplicates}, out of order {s.stale}, from other hosts {s.foreign}")
        print("  states seen: " + ", ".join(state.name for state in s.states))
        print("last message:")
        print("\n".join(_describe(client.last)))
        if commanding_seen:
            print("  note: the robot was COMMANDING (another client commanding it?): this check did not answer then")
        return 0


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the `robot` group."""
    robot = sub.add_parser("robot", help="at the robot: checks before a first session, the shoulder registration")
    robot_sub = robot.add_subparsers(dest="robot_command", required=True, metavar="SUBCOMMAND")
    check = robot_sub.add_parser(
        "check",
        help="listen as the FRI client does, monitor only (never commands): print the session state, quality, "
        "send period and joint positions, or what is wrong if nothing arrives (exit 0: messages arrived, 1: not)",
    )
    check.add_argument("--fri-port", type=int, default=DEFAULT_PORT, help=f"UDP port (default {DEFAULT_PORT})")
    check.add_argument("--robot-host", help="accept datagrams from this host only (default: any)")
    check.add_argument("--timeout", type=finite_float, default=5.0, help="wait this long for a first message, s")
    check.add_argument("--watch", type=finite_float, default=1.0, help="then monitor this long, s (default 1)")
    check.set_defaults(func=cmd_robot_check)
    add_register_command(robot_sub)
