"""The whole control tick over FRI: `cuffguard session run --backend fri` against `cuffguard fri emulate` (exp3,
each in its own process, UDP on loopback), at a 2 ms and a 1 ms send period.

    .venv/bin/python -m bench.fri_session            # 20 s per period
    .venv/bin/python -m bench.fri_session --quick    # 6 s per period

From the session's log: the tick (the robot's message read -> the command answered: the control law, the guard,
the encoding and the send; /timing tick_us, the first tick left out: it includes the wait for the robot) and the
answer's lateness after its message arrived (late_us), median and p99; answers later than half a period per
10,000 ticks; messages lost. From the emulator: the round trip (its send -> the answer's arrival), median and
p99, and its own overruns. The emulator runs under SCHED_FIFO 40 where permitted (a robot controller is a
real-time system), the control process under its own SCHED_FIFO 50; the emulator starts once the control process
has entered it (3 s after its log appears where that cannot be seen).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from controller.control.log_reader import read_log

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        port: int = s.getsockname()[1]
        return port


def _robot_priority() -> None:
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(40))


def _wait_listening(pid: int, log_path: Path) -> None:
    deadline = time.monotonic() + 120
    while not log_path.exists():
        if time.monotonic() > deadline:
            raise RuntimeError(f"{log_path} was not created")
        time.sleep(0.05)
    try:
        while os.sched_getscheduler(pid) & ~os.SCHED_RESET_ON_FORK != os.SCHED_FIFO:
            if time.monotonic() > deadline:
                raise RuntimeError("the control process did not start its loop")
            time.sleep(0.05)
        time.sleep(0.2)
    except (OSError, AttributeError):
        time.sleep(3.0)


def session(period_ms: int, duration_s: float, folder: Path) -> dict[str, Any]:
    """One session over FRI at period_ms; its figures."""
    port, log_path = _free_port(), folder / f"fri-{period_ms}ms.mcap"
    py = sys.executable
    client = subprocess.Popen(
        [py, "-m", "app.cli", "session", "run", "--backend", "fri", "--fri-port", str(port), "--robot-host",
         "127.0.0.1", "--send-period-ms", str(period_ms), "--profile", "demo", "--duration", str(duration_s),
         "--log", str(log_path), "--quiet"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    emulator = None
    try:
        _wait_listening(client.pid, log_path)
        emulator = subprocess.Popen(
            [py, "-m", "app.cli", "fri", "emulate", "--client", f"127.0.0.1:{port}", "--duration",
             str(duration_s + 60), "--send-period-ms", str(period_ms), "--scenario", "exp3", "--json"],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_robot_priority,
        )  # fmt: skip
        output, _ = client.communicate(timeout=duration_s + 120)
        emulator.send_signal(signal.SIGINT)
        report = json.loads(emulator.communicate(timeout=30)[0])
    finally:
        for proc in (client, emulator):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    log = read_log(log_path)
    tick_us = log.field("/timing", "tick_us")[1:]
    late_us = log.field("/timing", "late_us")[1:]
    link = [m for _, m in log.messages.get("/robot/link", [])]
    return {
        "period_ms": period_ms,
        "ended": output.strip().splitlines()[-1] if output.strip() else "",
        "ticks": int(tick_us.size),
        "tick_us": (float(np.median(tick_us)), float(np.percentile(tick_us, 99))) if tick_us.size else None,
        "late_us": (float(np.median(late_us)), float(np.percentile(late_us, 99))) if late_us.size else None,
        "late_per_10k": float(1e4 * np.mean(late_us > 0.5 * period_ms * 1e3)) if late_us.size else None,
        "lost": link[-1]["lost"] if link else None,
        "round_trip_ms": (report["latency_median_ms"], report["latency_p99_ms"]),
        "emulator_overruns": report["overruns"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="6 s per period instead of 20")
    args = parser.parse_args()
    duration = 6.0 if args.quick else 20.0
    print(f"bench.fri_session: exp3 over FRI on loopback, {duration:g} s per period (load: {os.getloadavg()[0]:.1f})")
    with tempfile.TemporaryDirectory() as tmp:
        for period in (2, 1):
            r = session(period, duration, Path(tmp))
            if r["tick_us"] is None:
                print(f"  {period} ms: no tick ({r['ended']})")
                continue
            print(
                f"  {period} ms: {r['ticks']} ticks; tick median {r['tick_us'][0]:.0f} us,"
                f" p99 {r['tick_us'][1]:.0f} us;"
                f" answer after arrival median {r['late_us'][0]:.0f} us, p99 {r['late_us'][1]:.0f} us;"
                f" late (> half a period) {r['late_per_10k']:.1f} per 10,000; lost {r['lost']}; round trip median"
                f" {r['round_trip_ms'][0]:.3f} ms, p99 {r['round_trip_ms'][1]:.3f} ms; emulator overruns"
                f" {r['emulator_overruns']}\n    {r['ended']}"
            )


if __name__ == "__main__":
    main()
