"""How a control process ended, from what it leaves: its exit status (when the server launched it and saw it
end), the outcome JSON it prints on stdout (DATA/sessions/<id>.out), its stderr (<id>.err), and the log's end.

    exit 0 -> finished    (the outcome's reason: "duration", "operator stop")
    exit 3 -> safe_state  (the outcome's reason: the safe-state entry; without an outcome, the log's first entry)
    exit 2 -> failed      (bad input: the stderr's last line)
    killed -> failed      ("killed by signal SIGKILL")
    unknown (the server restarted meanwhile): the outcome JSON if printed, else the log's events
"""

from __future__ import annotations

import contextlib
import json
import signal
import time
from pathlib import Path
from typing import Any, NamedTuple

from controller.control.log_reader import LogReadError, read_log, summarize

MCAP_MAGIC = b"\x89MCAP0\r\n"
TAIL_BYTES = 2000


class Ended(NamedTuple):
    status: str  # finished | safe_state | failed
    reason: str


def _tail(path: Path) -> str:
    with contextlib.suppress(OSError):
        with open(path, "rb") as f:
            f.seek(0, 2)
            f.seek(max(f.tell() - TAIL_BYTES, 0))
            return f.read().decode("utf-8", "replace").strip()
    return ""


def printed_outcome(out_path: Path) -> dict[str, Any] | None:
    """The outcome JSON the control process printed as its last stdout line, if it did."""
    lines = _tail(out_path).splitlines()
    with contextlib.suppress(ValueError, IndexError):
        data = json.loads(lines[-1])
        if isinstance(data, dict) and "reason" in data and "safe_state" in data:
            return data
    return None


def wait_for_complete_log(path: Path, timeout_s: float = 5.0) -> bool:
    """Wait until the log ends with MCAP's closing magic (the log writer finishes it after the control process
    ends, even a killed one); False if it does not within timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        with contextlib.suppress(OSError):
            with open(path, "rb") as f:
                f.seek(0, 2)
                if f.tell() >= 2 * len(MCAP_MAGIC):
                    f.seek(-len(MCAP_MAGIC), 2)
                    if f.read() == MCAP_MAGIC:
                        return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)


def log_summary(path: Path, session_id: int) -> dict[str, Any] | None:
    """summarize() of the log (complete or partial), with the download's file name; None if it has no data."""
    try:
        summary = summarize(read_log(path))
    except LogReadError:
        return None
    summary["file"] = f"session-{session_id}.mcap"
    return summary


def decide(exit_code: int | None, out_path: Path, err_path: Path, summary: dict[str, Any] | None) -> Ended:
    outcome = printed_outcome(out_path)
    if exit_code is not None and exit_code < 0:
        name = signal.Signals(-exit_code).name if -exit_code in signal.valid_signals() else str(-exit_code)
        return Ended("failed", f"the control process was killed by signal {name}")
    if outcome is not None and exit_code in (None, 0, 3):
        return Ended("safe_state" if outcome["safe_state"] else "finished", str(outcome["reason"]))
    if exit_code == 3:  # the safe state, and its outcome could not be printed (stdout's disk full): the log says why
        entries = summary["safe_state_entries"] if summary is not None else []
        last = (_tail(err_path).splitlines() or ["its outcome could not be written"])[-1]
        reason = str(entries[0]) if entries else f"the control process ended in the safe state: {last}"
        return Ended("safe_state", reason)
    if exit_code is not None:
        last = (_tail(err_path).splitlines() or ["no output"])[-1]
        return Ended("failed", f"the control process exited with status {exit_code}: {last}")
    # the server restarted while it ran, and it printed no outcome: the log tells what happened
    if summary is not None and summary["safe_state_entries"]:
        return Ended("safe_state", str(summary["safe_state_entries"][0]))
    if summary is not None and summary["complete"] and summary["stop_reason"]:
        return Ended("finished", str(summary["stop_reason"]))
    return Ended("failed", "the control process ended without an outcome (killed while the server was down?)")
