"""The log writer's CPU time per tick, keeping up and behind the loop (medians over runs).

    .venv/bin/python -m bench.log_writer [--duration 10] [--runs 5] [--scenario exp3]

Runs one simulated session at 500 Hz (faster than real time), keeps every frame the loop hands its writer, then
writes them again in memory through controller.control.log_writer.LogWriter, `--runs` times per case, timing each
frame with the process's CPU clock (the machine is shared: wall time would count the others' work). Cases:
- keeping up: the writer is never behind (the log as it is written when the machine is not overloaded);
- behind: every tick lags the newest frame by more than SCENE_MAX_LAG_S, so the scene's 30 Hz drawings (/tf,
  /scene/arm, the strain sphere) are dropped and only the arm poses are written (what the writer costs while it
  catches up);
- no scene: the project's JSON topics only (the log before issue 14's scene).
Prints, per case, the median over runs of: CPU per tick (mean over the session's ticks), the median tick, its 99th
percentile, and the writer's start (schemas, attachments, the scene's robot model: cheap here, where this process
has built the model before; the writer process builds it once, at its start, before the loop's first tick).
"""

from __future__ import annotations

import argparse
import copy
import io
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.log_size import _NullStatus, _Recorder
from controller.control import session
from controller.control.log_writer import LogWriter


def _record(scenario: str, duration_s: float) -> _Recorder:
    from app.cli import build_parser
    from app.cli.session import config_from_args

    with tempfile.TemporaryDirectory() as tmp:
        cli = build_parser().parse_args(["session", "run", "--profile", "demo", "--scenario", scenario,
                                         "--duration", str(duration_s), "--rate", "500", "--fast",
                                         "--log", str(Path(tmp) / "s.mcap")])  # fmt: skip
        original = session.SessionLog
        session.SessionLog = _Recorder  # type: ignore[misc]
        try:
            session.run_session(config_from_args(cli))
        finally:
            session.SessionLog = original  # type: ignore[misc]
    assert _Recorder.last is not None
    return _Recorder.last


def _run(rec: _Recorder, case: str) -> tuple[np.ndarray, float]:
    """CPU us of each tick frame (n,), and of the writer's start (us)."""
    scene = None if case == "no scene" else copy.deepcopy(rec.scene)
    status: Any = _NullStatus()
    log = LogWriter(io.BytesIO(), status, rec.builder, scene, 0.25, 0)
    clock = time.process_time_ns
    t0 = clock()
    log.start(rec.metadata, rec.attachments, int(rec.start_ns))
    start_us = (clock() - t0) / 1e3
    ticks = []
    for kind, name, t_ns, body in rec.frames:
        log.newest_ns = t_ns + (10**12 if case == "behind" else 0)
        t0 = clock()
        log.frame(kind, name, t_ns, body)
        if kind == "t":
            ticks.append(clock() - t0)
    log.finish()
    return np.asarray(ticks, dtype=float) / 1e3, start_us


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.log_writer", description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="session length, s (default 10)")
    parser.add_argument("--runs", type=int, default=5, help="writes of the session per case (default 5)")
    parser.add_argument("--scenario", default="exp3")
    args = parser.parse_args(argv)
    rec = _record(args.scenario, args.duration)
    n_ticks = sum(1 for frame in rec.frames if frame[0] == "t")
    print(f"== the log writer's CPU time per tick, {args.scenario} {args.duration:g} s at 500 Hz ({n_ticks} ticks), "
          f"median of {args.runs} runs; a tick is 2000 us")  # fmt: skip
    print(f"{'case':12s} {'mean us':>8s} {'median us':>10s} {'p99 us':>8s} {'start ms':>9s}")
    cases = ("keeping up", "behind", "no scene")
    results: dict[str, list[tuple[float, float, float, float]]] = {c: [] for c in cases}
    for _ in range(args.runs):
        for case in cases:  # interleaved, so that the machine's load falls on every case alike
            ticks, start_us = _run(rec, case)
            results[case].append((float(ticks.mean()), float(np.median(ticks)), float(np.percentile(ticks, 99)),
                                  start_us))  # fmt: skip
    medians = {c: [statistics.median(r[i] for r in results[c]) for i in range(4)] for c in cases}
    for case in cases:
        mean, median, p99, start = medians[case]
        print(f"{case:12s} {mean:8.0f} {median:10.0f} {p99:8.0f} {start / 1e3:9.1f}")
    up, behind = medians["keeping up"][0], medians["behind"][0]
    print(
        f"\nbehind, the writer drops the scene's drawings: {behind:.0f} us a tick against {up:.0f} keeping up "
        f"({up / behind:.2f}x faster to catch up)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
