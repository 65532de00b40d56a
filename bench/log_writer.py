"""The log writer's CPU time per tick, keeping up and behind the loop (medians over runs).

    .venv/bin/python -m bench.log_writer [--duration 10] [--runs 5] [--scenario exp3] [--live]

Runs one simulated session at 500 Hz (faster than real time), keeps every frame the loop hands its writer, then
writes them again in memory through controller.control.log_writer.LogWriter, `--runs` times per case, timing each
frame with the process's CPU clock (the machine is shared: wall time would count the others' work). Cases:
- keeping up: the writer is never behind (the log as it is written when the machine is not overloaded);
- behind: every tick lags the newest frame by more than SCENE_MAX_LAG_S, so the scene's 30 Hz drawings (/tf,
  /scene/arm, the strain sphere) are dropped and only the arm poses are written (what the writer costs while it
  catches up);
- no scene: the project's JSON topics only (the log before issue 14's scene).
With --live, every frame is handed to the writer at its log time (real time, as the loop hands them), and two
cases more: the log served live to Foxglove (controller.control.log_live) with no client, and with one client in
another process that subscribes to every topic and reads all it gets over loopback. The SDK sends from its own
threads in the writer's process: their CPU is in "total us" (the process's CPU time over the session, per tick),
and in the per-frame figures while they run beside a frame; "thread us" is the writer's own thread alone (what
competes with its Python work for the GIL; the SDK's threads do not hold it).
Prints, per case, the median over runs of: CPU per tick (mean over the session's ticks), the median tick, its 99th
percentile, and the writer's start (schemas, attachments, the scene's robot model: cheap here, where this process
has built the model before; the writer process builds it once, at its start, before the loop's first tick).
"""

from __future__ import annotations

import argparse
import copy
import io
import json
import multiprocessing
import statistics
import tempfile
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from bench.log_size import _NullStatus, _Recorder
from controller.control import session
from controller.control.log_live import SUBPROTOCOL, LiveServer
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


def _client(port: int, report: Connection) -> None:
    """A Foxglove client in its own process: subscribe to every channel, read until the server closes; report
    (messages, bytes) received."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    messages = received = 0
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None) as ws:  # type: ignore[list-item]
        json.loads(ws.recv())  # serverInfo
        channels = json.loads(ws.recv())["channels"]
        ws.send(
            json.dumps({"op": "subscribe", "subscriptions": [{"id": c["id"], "channelId": c["id"]} for c in channels]})
        )
        report.send("subscribed")
        try:
            while True:
                message = ws.recv()
                if isinstance(message, bytes) and message[:1] == b"\x01":
                    messages += 1
                    received += len(message)
        except ConnectionClosed:
            pass
    report.send((messages, received))


def _run(
    rec: _Recorder, case: str, paced: bool = False
) -> tuple[np.ndarray, float, tuple[float, float], tuple[int, int]]:
    """CPU us of each tick frame (n,), of the writer's start (us), the process's and the writer thread's CPU per
    tick over the session (us), and what a live client received (messages, bytes)."""
    scene = None if case == "no scene" else copy.deepcopy(rec.scene)
    status: Any = _NullStatus()
    live = LiveServer(0) if case.startswith("live") else None
    log = LogWriter(io.BytesIO(), status, rec.builder, scene, 0.25, 0, live=live)
    clock = time.process_time_ns
    t0 = clock()
    log.start(rec.metadata, rec.attachments, int(rec.start_ns))
    start_us = (clock() - t0) / 1e3
    client = None
    if case == "live, a client":
        assert live is not None and live.port is not None
        context = multiprocessing.get_context("spawn")
        report, child_end = context.Pipe(duplex=False)
        client = context.Process(target=_client, args=(live.port, child_end), daemon=True)
        client.start()
        assert report.recv() == "subscribed"
        time.sleep(0.2)  # the server has the subscriptions
    ticks = []
    first_ns = rec.frames[0][2]
    wall0, cpu0, thread0 = time.monotonic_ns(), clock(), time.thread_time_ns()
    for kind, name, t_ns, body in rec.frames:
        if paced:  # at the frame's log time, as the loop hands it over
            ahead_ns = (t_ns - first_ns) - (time.monotonic_ns() - wall0)
            if ahead_ns > 0:
                time.sleep(ahead_ns / 1e9)
        log.newest_ns = t_ns + (10**12 if case == "behind" else 0)
        t0 = clock()
        log.frame(kind, name, t_ns, body)
        if kind == "t":
            ticks.append(clock() - t0)
    n = max(1, len(ticks))
    per_tick_us = ((clock() - cpu0) / 1e3 / n, (time.thread_time_ns() - thread0) / 1e3 / n)
    log.finish()
    got = (0, 0)
    if client is not None:
        got = report.recv()
        client.join(10)
    return np.asarray(ticks, dtype=float) / 1e3, start_us, per_tick_us, got


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.log_writer", description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="session length, s (default 10)")
    parser.add_argument("--runs", type=int, default=5, help="writes of the session per case (default 5)")
    parser.add_argument("--scenario", default="exp3")
    parser.add_argument("--live", action="store_true", help="in real time, with the live Foxglove server's cases")
    args = parser.parse_args(argv)
    rec = _record(args.scenario, args.duration)
    n_ticks = sum(1 for frame in rec.frames if frame[0] == "t")
    print(f"== the log writer's CPU time per tick, {args.scenario} {args.duration:g} s at 500 Hz ({n_ticks} ticks), "
          f"median of {args.runs} runs; a tick is 2000 us{'; in real time' if args.live else ''}")  # fmt: skip
    print(f"{'case':16s} {'mean us':>8s} {'median us':>10s} {'p99 us':>8s} {'total us':>9s} {'thread us':>10s} "
          f"{'start ms':>9s}")  # fmt: skip
    cases: tuple[str, ...] = ("keeping up", "behind", "no scene")
    if args.live:
        cases = ("keeping up", "no scene", "live, no client", "live, a client")
    results: dict[str, list[tuple[float, ...]]] = {c: [] for c in cases}
    received: list[tuple[int, int]] = []
    for _ in range(args.runs):
        for case in cases:  # interleaved, so that the machine's load falls on every case alike
            ticks, start_us, (total_us, thread_us), got = _run(rec, case, paced=args.live)
            results[case].append((float(ticks.mean()), float(np.median(ticks)), float(np.percentile(ticks, 99)),
                                  total_us, thread_us, start_us))  # fmt: skip
            if case == "live, a client":
                received.append(got)
    medians = {c: [statistics.median(r[i] for r in results[c]) for i in range(6)] for c in cases}
    for case in cases:
        mean, median, p99, total, thread, start = medians[case]
        print(f"{case:16s} {mean:8.0f} {median:10.0f} {p99:8.0f} {total:9.0f} {thread:10.0f} {start / 1e3:9.1f}")
    if args.live:
        up = medians["keeping up"][3]
        for case in ("live, no client", "live, a client"):
            print(f"{case}: {medians[case][3]:.0f} us a tick of the writer's process against {up:.0f} without "
                  f"({medians[case][3] / up:.2f}x)")  # fmt: skip
        messages, size = (statistics.median(g[i] for g in received) for i in range(2))
        print(f"the client received {messages:.0f} messages ({size / 1e6:.1f} MB) a run; the log has "
              f"{sum(1 for f in rec.frames if f[0] != 'a')} frames")  # fmt: skip
        return 0
    up, behind = medians["keeping up"][0], medians["behind"][0]
    print(
        f"\nbehind, the writer drops the scene's drawings: {behind:.0f} us a tick against {up:.0f} keeping up "
        f"({up / behind:.2f}x faster to catch up)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
