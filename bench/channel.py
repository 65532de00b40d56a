"""What authenticating commands costs the control loop: CommandReceiver.poll per tick, as the loop calls it.

    .venv/bin/python -m bench.channel [--repeat 2000]

Cases: an empty socket (every tick), one authentic command, one forged small datagram, one forged datagram of
the largest size a receiver reads (MAX_COMMAND_BYTES), and a flood (the socket full of forged 48 kB datagrams:
one poll handles at most MAX_PER_POLL datagrams and POLL_BUDGET_BYTES). Prints medians and maxima in
microseconds; also the unauthenticated cost (json.loads of the same command) for the ratio.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import time
from collections.abc import Callable

from controller.control import telemetry
from controller.control.channel import Opener, Sealer, new_key
from controller.control.commands import parse_command
from controller.control.telemetry import CommandReceiver


def _timed(repeat: int, prepare: Callable[[], None], poll: Callable[[], object]) -> list[float]:
    out = []
    for _ in range(repeat):
        prepare()
        t0 = time.perf_counter()
        poll()
        out.append((time.perf_counter() - t0) * 1e6)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.channel", description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=2000)
    args = parser.parse_args(argv)
    key = new_key()
    rx = CommandReceiver(("127.0.0.1", 0), key=key)
    assert rx.port is not None and rx._sock is not None
    rx._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    target = ("127.0.0.1", rx.port)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sealer, forger = Sealer(key, "command"), Sealer(new_key(), "command")
    command = b'{"command": "threshold", "threshold": 2.6}'
    big = forger.seal(b"x" * (telemetry.MAX_COMMAND_BYTES - 100))

    def send(payload: bytes, n: int = 1) -> Callable[[], None]:
        def prepare() -> None:  # a fresh counter each time: refused for its MAC, not as a replay
            for _ in range(n):
                tx.sendto(forger.seal(payload), target)
            time.sleep(0.0002)  # delivered (loopback)

        return prepare

    def authentic() -> None:
        tx.sendto(sealer.seal(command), target)
        time.sleep(0.0002)

    big = b"x" * (telemetry.MAX_COMMAND_BYTES - 100)
    cases: dict[str, list[float]] = {
        "empty socket": _timed(args.repeat, lambda: None, rx.poll),
        "1 authentic command": _timed(args.repeat, authentic, rx.poll),
        "1 forged, 87 B": _timed(args.repeat, send(command), rx.poll),
        f"1 forged, {len(big) // 1024} kB": _timed(args.repeat // 4, send(big), rx.poll),
        "flood (24 forged of 48 kB queued)": _timed(args.repeat // 20, send(big, 3 * telemetry.MAX_PER_POLL), rx.poll),
    }
    plain = _timed(args.repeat, lambda: None, lambda: json.loads(command))
    # the checks alone (no socket), per datagram: the best of batches of 50 (the uncontended CPU cost; the
    # machine is shared, and a preempted batch says nothing about the checks)
    # (sealed beforehand with rising counters, so each is checked in full: MAC, not the cheap replay test)
    opener = Opener(key, "command", max_bytes=telemetry.MAX_COMMAND_BYTES)

    def best(datagrams: list[bytes], check: Callable[[bytes], object]) -> float:
        out = []
        for k in range(0, len(datagrams), 50):
            batch = datagrams[k : k + 50]
            t0 = time.perf_counter()
            for datagram in batch:
                check(datagram)
            out.append((time.perf_counter() - t0) / len(batch) * 1e6)
        return min(out)

    cpu_authentic = best([sealer.seal(command) for _ in range(args.repeat)],
                         lambda d: parse_command(opener.open(d) or b""))  # fmt: skip
    cpu_forged = best([forger.seal(command) for _ in range(args.repeat)], opener.open)
    cpu_forged_big = best([forger.seal(big) for _ in range(200)], opener.open)
    t0 = time.perf_counter()
    for _ in range(args.repeat):
        sealer.seal(command)
    cpu_seal = (time.perf_counter() - t0) / args.repeat * 1e6
    print(f"{'case':40s} {'median us':>10s} {'max us':>10s}")
    for name, us in cases.items():
        print(f"{name:40s} {statistics.median(us):10.1f} {max(us):10.1f}")
    print(f"{'(json.loads of the command alone)':40s} {statistics.median(plain):10.1f} {max(plain):10.1f}")
    print(f"checks alone, per datagram (best of batches): authentic command (MAC + parse) {cpu_authentic:.1f} us "
          f"(sealing one, the sender's side: {cpu_seal:.1f} us mean), forged 87 B {cpu_forged:.1f} us, "
          f"forged {len(big) // 1024} kB {cpu_forged_big:.1f} us")  # fmt: skip
    rejected = dict(rx.opener.rejected) if rx.opener else {}
    print(f"rejected: {rejected}; accepted: {rx.opener.accepted if rx.opener else 0}")
    rx.close()
    tx.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
