"""The link between a real server and its control process, attacked from another socket on this machine (issue 12):
forged commands (the plain JSON that any local process could send before, a wrong key, a made-up tag) change
nothing, spoofed telemetry never reaches a WebSocket client, and both are counted in the relayed telemetry
(commands_rejected, telemetry_rejected). The session key is in no file but the server's owner-only one, on no
command line, and gone when the session ends."""

from __future__ import annotations

import io
import json
import socket
import stat
from pathlib import Path

import httpx
from api_server import ServerProcess
from mcap.reader import make_reader
from test_api_sessions import DEMO, live_url, receive, token_of, wait_status
from websockets.sync.client import connect

from controller.control.channel import MAGIC, Sealer, new_key

pytest_plugins = ("conftest_api",)

FAST = {**DEMO, "realtime": False, "duration_s": 600.0}  # as fast as it goes, until stopped
ENDED = ("finished", "failed", "safe_state")


def test_forged_commands_and_spoofed_telemetry_reach_nothing(api: httpx.Client, server: ServerProcess) -> None:
    sid = api.post("/api/sessions", json=FAST).json()["id"]
    sessions = server.data_dir / "sessions"
    with connect(live_url(server, sid, token_of(api)), open_timeout=10) as ws:
        assert api.post(f"/api/sessions/{sid}/start").json()["status"] == "running"
        first = [json.loads(ws.recv(timeout=60))]  # the process starts (slowly on a loaded machine)
        first += receive(ws, lambda m: len(m) >= 5)
        assert first[-1]["commands_rejected"] == 0 and first[-1]["telemetry_rejected"] == 0
        config = json.loads((sessions / f"{sid}.json").read_text())
        key_file = sessions / f"{sid}.key"
        assert stat.S_IMODE(key_file.stat().st_mode) == 0o600
        key = key_file.read_text()
        assert key not in json.dumps(config)  # not in the config (which the log attaches)
        pid = _pid(server, sid)
        assert key.encode() not in Path(f"/proc/{pid}/cmdline").read_bytes()  # nor on the command line
        commands = ("127.0.0.1", config["command_port"])
        telemetry = ("127.0.0.1", config["telemetry_port"])
        spoof = json.dumps({**first[-1], "state": "spoofed", "alpha": [0.0, 90.0, 90.0]}).encode()
        forged_commands = [
            b'{"command": "threshold", "threshold": 100}',  # what any local process could do before
            b'{"command": "pause"}',
            Sealer(new_key(), "command").seal(b'{"command": "stop"}'),  # a key of its own
            MAGIC + (2**63).to_bytes(8, "big") + bytes(32) + b'{"command": "pause"}',  # a made-up tag
        ]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
            for datagram in forged_commands:
                attacker.sendto(datagram, commands)
            for datagram in (spoof, Sealer(new_key(), "telemetry").seal(spoof), b"\xff" * 100):
                attacker.sendto(datagram, telemetry)
        seen = receive(ws, lambda m: m and m[-1]["commands_rejected"] == 4 and m[-1]["telemetry_rejected"] == 3)
        seen += receive(ws, lambda m: len(m) >= 20)  # and afterwards
        assert all(m["state"] == "running" and m["zones_version"] == 1 for m in seen)  # nothing spoofed relayed
        row = api.get(f"/api/sessions/{sid}").json()
        assert row["status"] == "running" and row["threshold"]["overall_percent"] == 2.4
        assert api.post(f"/api/sessions/{sid}/stop").json()["status"] == "stopping"  # the API's own still works
    done = wait_status(api, sid, ENDED)
    assert done["status"] == "finished" and done["reason"] == "operator stop", done
    assert not key_file.exists()  # the key is gone with the session
    reader = make_reader(io.BytesIO(api.get(f"/api/sessions/{sid}/log").content))
    events = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/events"])]
    assert [e["reason"] for e in events if e["kind"] == "command"] == ["stop"]
    assert any(e["reason"] == "command datagrams rejected" for e in events)


def _pid(server: ServerProcess, session_id: int) -> int:
    import sqlite3

    with sqlite3.connect(server.data_dir / "cuffguard.sqlite3") as db:
        (pid,) = db.execute("SELECT pid FROM sessions WHERE id = ?", (session_id,)).fetchone()
    return int(pid)


def test_a_stop_crowded_out_by_a_flood_is_followed_by_sigterm(api: httpx.Client, server: ServerProcess) -> None:
    """A flood cannot forge a command but can crowd one out: with the control process's socket full of forged
    datagrams (the process frozen for a moment, so they pile up), the server's stop datagram is dropped by the
    kernel. The telemetry that follows never acknowledges it, so the server sends SIGTERM: the session ends
    through the same hold, not after its 600 s."""
    import os
    import signal
    import time

    sid = api.post("/api/sessions", json=FAST).json()["id"]
    with connect(live_url(server, sid, token_of(api)), open_timeout=10) as ws:
        assert api.post(f"/api/sessions/{sid}/start").json()["status"] == "running"
        json.loads(ws.recv(timeout=60))
        config = json.loads((server.data_dir / "sessions" / f"{sid}.json").read_text())
        pid = _pid(server, sid)
        os.kill(pid, signal.SIGSTOP)
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as attacker:
                # large datagrams, then ever smaller ones into what room is left: its receive buffer full
                for size, count in ((60_000, 64), (8000, 64), (1000, 256), (100, 1000), (1, 4000)):
                    for _ in range(count):
                        attacker.sendto(b"x" * size, ("127.0.0.1", config["command_port"]))
            assert api.post(f"/api/sessions/{sid}/stop").json()["status"] == "stopping"  # dropped: the socket is full
            time.sleep(0.3)
        finally:
            os.kill(pid, signal.SIGCONT)
    done = wait_status(api, sid, ENDED, timeout_s=60.0)
    assert done["status"] == "finished" and done["reason"] == "terminated (signal)", done
    assert f"session {sid} did not acknowledge its stop: SIGTERM" in server.output()
