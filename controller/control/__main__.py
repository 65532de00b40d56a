"""Module entry point the server launches: `python -m controller.control --config SESSION.json`.

Exit status: 0 when the session ended normally (duration or operator stop), 3 when it ended in the safe state,
2 on bad input (the config, the maps, an existing log file): nothing was started then. The status stands even when
stdout cannot take the outcome (a full disk).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from pydantic import ValidationError

from controller.control.config import SessionConfig
from controller.control.session import run_session
from controller.errors import ControllerError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m controller.control", description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, required=True, help="a SessionConfig as JSON")
    args = parser.parse_args(argv)
    try:
        config = SessionConfig.model_validate_json(args.config.read_text(encoding="utf-8"))
    except (OSError, ValidationError) as exc:
        print(f"controller: bad session config {args.config}: {exc}", file=sys.stderr)
        return 2
    try:
        outcome = run_session(config, handle_signals=True)
    except (ControllerError, OSError) as exc:
        print(f"controller: {exc}", file=sys.stderr)
        return 2
    _print_outcome(json.dumps(outcome._asdict()))
    return 3 if outcome.safe_state else 0


def _print_outcome(line: str) -> None:
    """The outcome on stdout; a stdout that cannot take it (its disk full) must not change the exit status, which
    still says how the session ended (the server then reads the reason from the log)."""
    try:
        print(line, flush=True)
    except OSError:
        sys.stdout = open(os.devnull, "w")  # the exit's flush of the failed stdout is dropped


if __name__ == "__main__":
    sys.exit(main())
