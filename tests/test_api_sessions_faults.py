"""Session faults against real server processes: the control process killed mid-session (the session is
marked failed, its log complete and readable), and the server killed mid-session and started again (the
session is adopted, or reconciled from what the control process left, and its log is complete)."""

from __future__ import annotations

import io
import json
import os
import signal
import sqlite3
import time
from pathlib import Path

import httpx
from api_server import ServerProcess, login
from mcap.reader import make_reader
from test_api_sessions import DEMO, live_url, receive, token_of, wait_status
from websockets.sync.client import connect

pytest_plugins = ("conftest_api",)

FAST = {**DEMO, "realtime": False, "duration_s": 600.0}  # as fast as it goes, until stopped
ENDED = ("finished", "failed", "safe_state")


def pid_of(data_dir: Path, session_id: int) -> int:
    with sqlite3.connect(data_dir / "cuffguard.sqlite3") as db:
        (pid,) = db.execute("SELECT pid FROM sessions WHERE id = ?", (session_id,)).fetchone()
    return int(pid)


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def start_and_follow(api: httpx.Client, server: ServerProcess, body: dict) -> int:
    """A session of `body` started and followed until its telemetry flows; stopped if it does not (a session left
    running keeps the robot busy for its 600 s: every later test's start got 409, found under load)."""
    sid = int(api.post("/api/sessions", json=body).json()["id"])
    with connect(live_url(server, sid, token_of(api)), open_timeout=10) as ws:
        assert api.post(f"/api/sessions/{sid}/start").status_code == 200
        try:
            receive(ws, lambda m: len(m) >= 10)
        except BaseException:
            api.post(f"/api/sessions/{sid}/stop")
            raise
    return sid


def assert_complete_log(api: httpx.Client, sid: int) -> dict:
    log = api.get(f"/api/sessions/{sid}/log")
    assert log.status_code == 200
    reader = make_reader(io.BytesIO(log.content))
    assert sum(1 for _ in reader.iter_messages(topics=["/safety"])) > 10
    summary = api.get(f"/api/sessions/{sid}/summary").json()
    assert summary["complete"] is True, summary
    return dict(summary)


def test_a_killed_control_process_fails_the_session_and_leaves_a_readable_log(
    api: httpx.Client, server: ServerProcess
) -> None:
    sid = start_and_follow(api, server, FAST)
    os.kill(pid_of(server.data_dir, sid), signal.SIGKILL)
    done = wait_status(api, sid, ENDED)
    assert done["status"] == "failed" and "SIGKILL" in done["reason"], done
    assert_complete_log(api, sid)  # the log writer completed it


def test_a_silent_control_process_is_flagged_unresponsive_not_killed(api: httpx.Client, server: ServerProcess) -> None:
    sid = start_and_follow(api, server, FAST)
    pid = pid_of(server.data_dir, sid)
    os.kill(pid, signal.SIGSTOP)  # frozen: no telemetry (simulated time, so no deadline misses after)
    try:
        deadline = time.monotonic() + 10
        while not (state := api.get(f"/api/sessions/{sid}").json())["unresponsive"]:
            assert time.monotonic() < deadline, state
            time.sleep(0.2)
        assert state["status"] == "running" and "no telemetry" in state["reason"] and alive(pid)
    finally:
        os.kill(pid, signal.SIGCONT)
    deadline = time.monotonic() + 10
    while api.get(f"/api/sessions/{sid}").json()["unresponsive"]:
        assert time.monotonic() < deadline
        time.sleep(0.2)
    api.post(f"/api/sessions/{sid}/stop")
    assert wait_status(api, sid, ENDED)["status"] == "finished"


def test_a_server_killed_mid_session_adopts_or_reconciles_it(tmp_path: Path) -> None:
    server = ServerProcess(tmp_path).start()
    try:
        with login(server.url) as api:
            running = start_and_follow(api, server, FAST)
            short = api.post("/api/sessions", json={**DEMO, "realtime": False, "duration_s": 3.0}).json()["id"]
        pid = pid_of(tmp_path, running)
    finally:
        server.kill()  # a crash: no shutdown at all
    assert alive(pid)  # the control process does not need the server
    again = ServerProcess(tmp_path).start()
    try:
        assert f"reconciled session(s) [{running}]" in again.output()
        with login(again.url) as api:
            state = api.get(f"/api/sessions/{running}").json()
            assert state["status"] == "running" and alive(pid), state  # adopted: still running, watched again
            with connect(live_url(again, running, token_of(api)), open_timeout=10) as ws:
                assert json.loads(ws.recv(timeout=10))["state"] == "running"  # its telemetry relayed again
            assert api.post(f"/api/sessions/{running}/stop").json()["status"] == "stopping"
            done = wait_status(api, running, ENDED)
            assert done["status"] == "finished" and done["reason"] == "operator stop", done
            assert done["exit_code"] is None  # not the restarted server's child: the outcome came from its output
            assert assert_complete_log(api, running)["stop_reason"] == "operator stop"

            # a session that ends while the server is down is reconciled from what it left
            with connect(live_url(again, short, token_of(api)), open_timeout=10) as ws:
                assert api.post(f"/api/sessions/{short}/start").status_code == 200
                receive(ws, lambda m: len(m) >= 1)
            pid = pid_of(tmp_path, short)
    finally:
        again.kill()
    deadline = time.monotonic() + 30
    while alive(pid):
        assert time.monotonic() < deadline, "the short session did not end"
        time.sleep(0.1)
    third = ServerProcess(tmp_path).start()
    try:
        with login(third.url) as api:
            done = api.get(f"/api/sessions/{short}").json()
            assert done["status"] == "finished" and done["reason"] == "duration", done
            assert assert_complete_log(api, short)["stop_reason"] == "duration"
    finally:
        third.stop()
