"""The `cuffguard` command line.

    cuffguard demo                      the safety core on the demo patient: zones, a reference check, a figure
    cuffguard maps info FILE            what a strain-map file holds
    cuffguard maps import-baton DIR     convert the TU Delft (BATON) .npy layout into a cuffguard map file
    cuffguard zones MAPS                compute the unsafe zones of a map file for a threshold (JSON, figure)
    cuffguard reference ZONES AR PE SE  the safe reference for one pose
    cuffguard session run ...           one control session (MuJoCo stand-in) with its MCAP log
    cuffguard log summary|plot FILE     a session log in figures, or as the thesis-style figure
    cuffguard robot check               listen to the robot over FRI, monitor only: what arrives, or what is wrong
    cuffguard robot register            shoulder registration: a transparent session, the sphere fit of the elbow path
    cuffguard fri emulate ...           the robot side of FRI over UDP (MuJoCo stand-in), with injectable faults

Every command validates its inputs and exits with status 2 and a one-line message on bad input; files are
written atomically (temp file, then rename), so a failed run leaves nothing half-written. Output into a pipe that
closes (`cuffguard ... | head -1`) ends the command quietly, with status 141.

Modules, one per command group: safety (demo, zones, reference), maps, session, log, serve, robot, fri; common (input
errors, argument types). `python -m app.cli` runs main (__main__.py), as the `cuffguard` script does.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Sequence

from app.cli import fri, log, maps, robot, safety, serve, session
from app.cli.common import UsageError
from controller.errors import ControllerError

# each module registers its commands with add_commands(sub)
COMMAND_GROUPS = (safety, maps, session, log, serve, robot, fri)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cuffguard",
        description="cuffguard: a biomechanics-aware safety layer for robot-mediated rotator-cuff rehabilitation. "
        "Angles are [AR, PE, SE] in degrees; strain is in percent.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in COMMAND_GROUPS:
        group.add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; its exit status. A closed stdout (`cuffguard ... | head -1`) ends it quietly, with the
    status of a process killed by SIGPIPE (141), as the usual command-line tools do. Not by restoring SIGPIPE's
    default action: that would kill a `session run` at once, without the hold that ends a session safely."""
    try:
        try:
            return _run(argv)
        finally:
            sys.stdout.flush()  # a closed pipe shows here, not as a traceback at the interpreter's exit
    except BrokenPipeError:
        with contextlib.suppress(OSError, ValueError):  # anything still buffered goes nowhere, silently
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE


def _run(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except BrokenPipeError:
        raise
    except (UsageError, ControllerError, OSError) as exc:
        print(f"cuffguard: error: {exc}", file=sys.stderr)
        return 2
