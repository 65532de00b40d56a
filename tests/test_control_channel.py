"""Authenticated commands and telemetry (controller/control/channel.py, telemetry.py, commands.parse_command):
sealed datagrams open, forged, replayed, malformed and oversized ones are refused by reason and counted, a
flood costs the loop a bounded time per tick, and a real control process started as the server starts it takes
none of them (its threshold and state unchanged, the count in its telemetry and log)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from controller.control import telemetry
from controller.control.channel import KEY_ENV, MAGIC, ChannelError, Opener, Sealer, new_key, parse_key
from controller.control.commands import CommandError, parse_command
from controller.control.log_reader import read_log
from controller.control.telemetry import CommandReceiver, CommandSender, open_telemetry

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"
KEY = new_key()


def test_sealed_datagrams_open_and_every_bad_one_is_refused_by_reason() -> None:
    sealer, opener = Sealer(KEY, "command"), Opener(KEY, "command", max_bytes=1000)
    first = sealer.seal(b'{"command": "pause"}')
    assert opener.open(first) == b'{"command": "pause"}'
    assert opener.open(first) is None  # the same datagram again
    later = sealer.seal(b'{"command": "resume"}')
    tampered = bytearray(later)
    tampered[-2] ^= 1
    assert opener.open(bytes(tampered)) is None  # one bit of the payload changed
    assert opener.open(Sealer(new_key(), "command").seal(b'{"command": "stop"}')) is None  # another key
    assert opener.open(Sealer(KEY, "telemetry").seal(b'{"command": "stop"}')) is None  # the other direction
    assert opener.open(b'{"command": "threshold", "threshold": 100}') is None  # the attack of issue 12
    assert opener.open(MAGIC + b"\x00" * 10) is None  # too short
    assert opener.open(sealer.seal(b"x" * 1000)) is None  # over max_bytes
    assert dict(opener.rejected) == {"replayed": 1, "forged": 3, "malformed": 2, "oversized": 1}
    assert opener.open(later) == b'{"command": "resume"}' and opener.accepted == 2  # the untampered one still
    older = sealer.seal(b'{"command": "pause"}')
    newer = sealer.seal(b'{"command": "resume"}')
    assert opener.open(newer) is not None and opener.open(older) is None  # overtaken: refused, as a replay
    assert opener.rejected["replayed"] == 2


def test_keys_and_counters() -> None:
    assert len(KEY) == 32 and new_key() != KEY
    assert parse_key(KEY.hex()) == KEY
    for bad in ("", "zz" * 32, KEY.hex()[:-2]):
        with pytest.raises(ChannelError, match="64 hex digits"):
            parse_key(bad)
    with pytest.raises(ChannelError, match="32 bytes"):
        Sealer(b"short", "command")
    sealer = Sealer(KEY, "command")
    sealer.advance_past(2**62)  # a receiver that took a counter far ahead (a clock that stepped back)
    assert int.from_bytes(sealer.seal(b"{}")[4:12], "big") > 2**62


@pytest.mark.parametrize(
    ("payload", "why"),
    [
        (b'{"command": "threshold", "threshold": NaN}', "NaN"),
        (b'{"command": "threshold", "threshold": Infinity}', "Infinity"),
        (b'{"command": "threshold", "threshold": 1e999}', "finite"),
        (b'{"command": "threshold", "threshold": true}', "finite"),
        (b'{"command": "threshold", "threshold": 100.5}', r"\[0, 100\]"),
        (b'{"command": "threshold", "threshold": {"supraspinatus": -1}}', r"\[0, 100\]"),
        (b'{"command": "threshold", "threshold": {}}', "non-empty"),
        (b'{"command": "pause", "threshold": 3}', "keys"),
        (b'{"command": "zones", "zones": [1]}', "zone set"),
        (b'{"command": "explode"}', "one of"),
        (b"[1, 2]", "one of"),
        (b"\xff\xfe", "one JSON object"),
        (b"[" * 100_000, "one JSON object"),
    ],
)
def test_command_payloads_that_are_not_commands(payload: bytes, why: str) -> None:
    with pytest.raises(CommandError, match=why):
        parse_command(payload)


def test_command_payloads_that_are() -> None:
    assert parse_command(b'{"command": "stop"}') == {"command": "stop"}
    assert parse_command(b'{"command": "threshold", "threshold": 2}') == {"command": "threshold", "threshold": 2.0}
    per_tendon = parse_command(b'{"command": "threshold", "threshold": {"supraspinatus": 2.5}}')
    assert per_tendon["threshold"] == {"supraspinatus": 2.5}


def test_telemetry_that_is_not_json_objects_is_refused() -> None:
    sealer, opener = Sealer(KEY, "telemetry"), Opener(KEY, "telemetry")
    assert open_telemetry(opener, sealer.seal(b'{"t": 1.0, "state": "running"}')) == {"t": 1.0, "state": "running"}
    assert open_telemetry(opener, sealer.seal(b'{"t": NaN}')) is None
    assert open_telemetry(opener, sealer.seal(b"[1]")) is None
    assert open_telemetry(opener, b'{"t": 2.0, "state": "spoofed"}') is None
    assert opener.rejected_total == 3


def test_a_flood_costs_the_loop_a_bounded_time_per_tick() -> None:
    """Forged 48 kB datagrams (the largest a receiver reads) and oversized ones, thousands of them: each poll
    handles at most MAX_PER_POLL datagrams and POLL_BUDGET_BYTES, in well under a tick, and an authentic
    command sent after the flood still arrives once the socket drains."""
    rx = CommandReceiver(("127.0.0.1", 0), key=KEY)
    assert rx.port is not None
    rx._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # type: ignore[union-attr]
    forger = Sealer(new_key(), "command")
    big = forger.seal(b"x" * (telemetry.MAX_COMMAND_BYTES - 100))
    huge = forger.seal(b"x" * 60_000)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for k in range(60):
            s.sendto(big if k % 2 else huge, ("127.0.0.1", rx.port))
    sender = CommandSender(rx.port, KEY)
    sender.send({"command": "pause"})
    time.sleep(0.05)
    costs, got = [], []
    for _ in range(100):
        t0 = time.perf_counter()
        got += rx.poll()
        costs.append(time.perf_counter() - t0)
        if got:
            break
    sender.close()
    rx.close()
    assert got == [{"command": "pause"}]
    assert rx.opener is not None and rx.opener.rejected["forged"] == 30 and rx.opener.rejected["oversized"] == 30
    assert max(costs) < 2e-3  # s: a tick at 500 Hz (measured ~0.1 ms; the machine is shared)


def _telemetry_until(listener: socket.socket, opener: Opener, until: Any, timeout_s: float = 60.0) -> list[dict]:
    out: list[dict[str, Any]] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            message = open_telemetry(opener, listener.recv(65536))
        except TimeoutError:
            continue
        if message is not None:
            out.append(message)
            if until(out):
                return out
    raise AssertionError(f"telemetry did not show it: {out[-1:]}")


def test_a_running_control_process_takes_no_forged_replayed_or_malformed_command(tmp_path: Path) -> None:
    """The control process as the server starts it (its key in its environment only), attacked from another
    socket on this machine: the commands of issue 12 as plain JSON, with a wrong key, replayed, with NaN, and
    oversized. None is applied (the state stays running, the zones version 1, no command in the log); all are
    counted in its telemetry (commands_rejected) and its log (a warning event)."""
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(0.5)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        command_port = s.getsockname()[1]
    profile = json.loads((DEMO / "patient.json").read_text())
    from controller.control.config import PatientPlacement

    config = {
        "patient": {k: profile[k] for k in PatientPlacement.model_fields if k in profile},
        "maps_path": str(DEMO / "strainmaps.npz"),
        "log_path": str(tmp_path / "s.mcap"),
        "duration_s": 600.0,
        "realtime": False,  # as fast as it simulates: no deadline can end it on a loaded machine
        "telemetry_port": listener.getsockname()[1],
        "command_port": command_port,
    }
    (tmp_path / "config.json").write_text(json.dumps(config))
    env = {**os.environ, KEY_ENV: KEY.hex()}
    proc = subprocess.Popen([sys.executable, "-m", "controller.control", "--config", str(tmp_path / "config.json")],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    opener = Opener(KEY, "telemetry")
    try:
        _telemetry_until(listener, opener, lambda m: m[-1]["state"] == "running")
        target = ("127.0.0.1", command_port)
        legit = Sealer(KEY, "command")
        resume = legit.seal(b'{"command": "resume"}')  # authentic, and a no-op while running
        attacks = [
            b'{"command": "threshold", "threshold": 100}',  # issue 12's: plain JSON
            b'{"command": "pause"}',
            Sealer(new_key(), "command").seal(b'{"command": "threshold", "threshold": 100}'),  # a wrong key
            MAGIC + (2**63).to_bytes(8, "big") + b"\x00" * 32 + b'{"command": "stop"}',  # a made-up tag
            Sealer(KEY, "telemetry").seal(b'{"command": "pause"}'),  # a telemetry datagram as a command
            resume,  # replayed (the authentic one went first)
            legit.seal(b'{"command": "threshold", "threshold": NaN}'),  # authentic but NaN
            legit.seal(b'{"command": "threshold", "threshold": 1e999}'),
            legit.seal(b"not json"),
            b"\x00",
            b"x" * 60_000,  # oversized
        ]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
            attacker.sendto(resume, target)
            time.sleep(0.2)
            for datagram in attacks:
                attacker.sendto(datagram, target)
        seen = _telemetry_until(listener, opener, lambda m: m[-1]["commands_rejected"] >= len(attacks))
        assert seen[-1]["commands_rejected"] == len(attacks)
        assert all(m["state"] == "running" and m["zones_version"] == 1 for m in seen)
        later = _telemetry_until(listener, opener, lambda m: len(m) >= 20)
        assert all(m["state"] == "running" and m["zones_version"] == 1 for m in later)  # nothing happened later
        CommandSender(command_port, KEY).send({"command": "stop"})  # the authentic stop
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        listener.close()
    assert proc.returncode == 0, proc.stderr.read() if proc.stderr else ""
    log = read_log(tmp_path / "s.mcap")
    events = [(m["kind"], m["reason"], m["detail"]) for _, m in log.messages["/events"]]
    commands = [reason for kind, reason, _ in events if kind == "command"]
    assert commands == ["resume", "stop"]  # the authentic ones only
    warnings = [detail for kind, reason, detail in events if reason == "command datagrams rejected"]
    assert warnings and warnings[-1].startswith(f"{len(attacks)} so far")
    assert "forged 3" in warnings[-1] and "replayed 1" in warnings[-1] and "oversized 1" in warnings[-1]
    assert {m["zones_version"] for _, m in log.messages["/safety"]} == {1}
    assert json.loads(log.metadata["session"]["threshold"]) == 2.4
    assert KEY.hex() not in json.dumps(log.attachments["config.json"].decode())  # the key is not in the log


def test_a_command_port_without_a_key_is_refused(tmp_path: Path) -> None:
    from controller.control.config import PatientPlacement, SessionConfig
    from controller.control.session import run_session

    profile = json.loads((DEMO / "patient.json").read_text())
    placement = PatientPlacement(**{k: profile[k] for k in PatientPlacement.model_fields if k in profile})
    config = SessionConfig(patient=placement, maps_path=DEMO / "strainmaps.npz",
                           log_path=tmp_path / "s.mcap", command_port=0, realtime=False)  # fmt: skip
    os.environ.pop(KEY_ENV, None)
    with pytest.raises(ChannelError, match=KEY_ENV):
        run_session(config)
    assert not (tmp_path / "s.mcap").exists()
    with pytest.raises(Exception, match="session key"):
        CommandReceiver(("127.0.0.1", 0))


def test_the_cli_refuses_ports_without_a_key(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != KEY_ENV}
    run = subprocess.run([sys.executable, "-m", "app.cli", "session", "run", "--command-port", "0", "--fast", "--quiet",
                          "--duration", "1", "--log", str(tmp_path / "s.mcap")],
                         cwd=REPO, env=env, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert run.returncode == 2 and KEY_ENV in run.stderr, run.stderr
    assert not (tmp_path / "s.mcap").exists()
