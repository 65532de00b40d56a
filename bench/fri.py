"""FRI benchmarks: the codec per message (the hand-written one beside the protobuf package's, same process), and
the round trip FriClient <-> emulator over UDP on loopback at 1 kHz (the emulator in its own process).

    .venv/bin/python -m bench.fri            # codec, then 10 s at 1 kHz (10,000 messages)
    .venv/bin/python -m bench.fri --quick    # fewer messages

Round trip: the emulator's figures (from its send to the answer's arrival; late: after the next message was due;
missing: never), the client answering each message at once with zero torques. Both processes get SCHED_FIFO
(priority 10) once the emulator runs, where permitted (the output says); the client's first answer is
after that.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from controller.backends.fri import protocol
from controller.backends.fri.client import FriClient
from controller.backends.fri.errors import FriFault
from controller.backends.fri.protocol import (
    ClientCommandMode,
    CommandMessage,
    ConnectionQuality,
    ControlMode,
    DriveState,
    MonitoringMessage,
    OperationMode,
    SafetyState,
    SessionState,
    decode_monitoring,
    encode_command,
    encode_monitoring,
)

REPO = Path(__file__).resolve().parents[1]
FIFO_PRIORITY = 10


def sample_message() -> MonitoringMessage:
    """A monitoring message as the emulator sends it in COMMANDING_ACTIVE (every field set)."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-2, 2, 7)
    return MonitoringMessage(
        sequence_counter=123_456,
        reflected_sequence_counter=123_455,
        session_state=SessionState.COMMANDING_ACTIVE,
        quality=ConnectionQuality.EXCELLENT,
        measured_q_rad=q,
        measured_torque_nm=rng.uniform(-50, 50, 7),
        external_torque_nm=rng.uniform(-2, 2, 7),
        send_period_ms=1,
        receive_multiplier=1,
        safety_state=SafetyState.NORMAL,
        operation_mode=OperationMode.T1,
        drive_states=(DriveState.ACTIVE,) * 7,
        control_mode=ControlMode.JOINT_IMPEDANCE,
        client_command_mode=ClientCommandMode.TORQUE,
        commanded_q_rad=q,
        commanded_torque_nm=rng.uniform(-5, 5, 7),
        ipo_q_rad=q,
        timestamp_s=1_797_000_000.123456,
    )


def per_message_us(fn: Callable[[], object], n: int) -> np.ndarray:
    """Every call timed separately (perf_counter_ns), us (n,)."""
    t = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        fn()
        t[k] = clock() - t0
    return t / 1000.0


def _cycle(
    data: bytes,
    decode: Callable[[bytes], MonitoringMessage],
    encode: Callable[[CommandMessage], bytes],
    tau: np.ndarray,
) -> Callable[[], bytes]:
    """One client cycle: decode the monitoring message, encode the torque answer to it."""

    def cycle() -> bytes:
        msg = decode(data)
        q = msg.ipo_q_rad if msg.ipo_q_rad is not None else msg.measured_q_rad
        return encode(
            CommandMessage(
                sequence_counter=1,
                reflected_sequence_counter=msg.sequence_counter,
                joint_position_rad=q,
                joint_torque_nm=tau,
            )
        )

    return cycle


def bench_codec(n: int) -> dict[str, tuple[float, float]]:
    """decode(monitoring) + encode(command answer) per message, hand-written and protobuf: (median, p99) us."""
    data = encode_monitoring(sample_message())
    tau = np.linspace(-1, 1, 7)
    codecs: list[tuple[str, Callable[[bytes], MonitoringMessage], Callable[[CommandMessage], bytes]]] = [
        ("hand-written", decode_monitoring, encode_command),  # the robot's layout learnt (protocol._shape)
        ("hand-written, general", protocol._decode_monitoring, encode_command),  # every datagram parsed in full
    ]
    try:
        from bench import fri_protobuf as pb
    except ImportError:
        print("  (the protobuf package is not installed: pip install protobuf, for the comparison)")
    else:
        codecs.append(("protobuf " + pb.protobuf_version(), pb.decode_monitoring, pb.encode_command))
    print(f"\n== FRI codec: decode a monitoring message ({len(data)} bytes) + encode its answer, {n} messages")
    print("   (target: decode + encode <= 20 us median)")
    out = {}
    for name, decode, encode in codecs:
        cycle = _cycle(data, decode, encode, tau)
        per_message_us(cycle, 200)  # warm up
        both = per_message_us(cycle, n)
        dec = per_message_us(lambda decode=decode: decode(data), n)  # type: ignore[misc]
        out[name] = (float(np.median(both)), float(np.percentile(both, 99)))
        print(
            f"  {name:26s} decode + encode: median {np.median(both):6.1f} us, p99 {np.percentile(both, 99):6.1f} us"
            f" (decode alone: median {np.median(dec):.1f} us)"
        )
    names = list(out)
    for other in names[1:]:
        print(f"  ratio {other} / {names[0]}: {out[other][0] / out[names[0]][0]:.2f}")
    return out


def _fifo(pid: int) -> bool:
    """SCHED_FIFO for the process `pid` (0: this one) where permitted."""
    try:
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
    except (PermissionError, OSError, AttributeError):
        return False
    return True


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def bench_round_trip(duration_s: float, send_period_ms: int = 1) -> dict[str, object]:
    """FriClient here, `cuffguard fri emulate` in a subprocess, over loopback; the emulator's report."""
    print(f"\n== FRI round trip client <-> emulator, loopback, {1000 / send_period_ms:.0f} Hz, {duration_s:g} s")
    print("   (target: fewer than 0.5 % late answers, i.e. < 50 per 10,000)")
    client = FriClient(port=_free_port(), bind_host="127.0.0.1", timeout_s=30.0)
    cmd = [sys.executable, "-m", "app.cli", "fri", "emulate", "--client", f"127.0.0.1:{client.port}"]
    cmd += ["--duration", f"{duration_s:g}", "--send-period-ms", str(send_period_ms), "--scenario", "passive", "--json"]
    emulator = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, text=True)
    tau = np.zeros(7)
    fifo = False
    try:
        client.receive(timeout_s=60.0)  # the emulator has started (imports at normal priority)
        fifo = _fifo(0) and _fifo(emulator.pid)
        while True:
            client.answer(joint_torque_nm=tau)
            try:
                client.receive(timeout_s=0.5)
            except FriFault as exc:
                if exc.reason == "timeout":
                    break
                raise
        out, _ = emulator.communicate(timeout=60)
    finally:
        client.close()
        if emulator.poll() is None:
            emulator.kill()
    report = json.loads(out)
    n = report["messages"]
    per = 1e4 / n if n else float("nan")
    print(
        f"  SCHED_FIFO {FIFO_PRIORITY} for client and emulator: {'yes' if fifo else 'no (not permitted)'}; "
        f"load average {os.getloadavg()[0]:.1f} (2 cores)"
    )
    print(
        f"  {n} messages: latency median {report['latency_median_ms']:.3f} ms, p99 {report['latency_p99_ms']:.3f} ms; "
        f"late {report['late'] * per:.0f}, missing {report['missing'] * per:.0f} per 10,000 "
        f"(on time {report['on_time']}, emulator overruns {report['overruns']}); final {report['final_state']}"
    )
    return dict(report)


def bench_fri(quick: bool = False) -> None:
    bench_codec(5_000 if quick else 20_000)
    bench_round_trip(3.0 if quick else 10.0)


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.fri", description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer messages")
    bench_fri(parser.parse_args().quick)


if __name__ == "__main__":
    main()
