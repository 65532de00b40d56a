"""A real cuffguard server process for the API tests, and pytest fixtures around it.

The fixtures are in tests/conftest_api.py (`pytest_plugins = ("conftest_api",)` in a test module). ServerProcess starts
`python -m app.cli serve --port 0 --data DIR` (a random free loopback port, printed by the server), waits until
it answers, and stops it with SIGTERM (SIGKILL if it hangs). `running_session` and `stopped_after` start and stop
sessions on it so that a session never outlives its test, failed or not (one left running keeps the robot busy:
every later test's start gets 409).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
DEMO_MAPS = REPO / "profiles" / "demo" / "strainmaps.npz"
ADMIN_PASSWORD = "test-clinician-pw-1"
_ADDRESS = re.compile(r"serving on (https?://\S+)")
ENDED = ("finished", "failed", "safe_state")  # a session's statuses once it has ended
# A session of the demo patient simulated as fast as it goes, stopped by the test: it keeps the robot busy and its
# telemetry flowing, with no deadlines a shared machine's stalls could miss (exp3 meets a zone near 1.8 s)
BUSY = {"patient_id": 1, "scenario": "exp3", "realtime": False, "duration_s": 3600.0, "rate_hz": 200.0}


class ServerProcess:
    """`cuffguard serve` in a subprocess on `data_dir`. Output lines are collected in `lines`."""

    def __init__(self, data_dir: Path, env: dict[str, str] | None = None, args: tuple[str, ...] = ()) -> None:
        self.data_dir = data_dir
        self.args = args  # more `cuffguard serve` flags
        # the 3D view on any free port: tests never collide with a server on the default 8081
        base = {"CUFFGUARD_ADMIN_PASSWORD": ADMIN_PASSWORD, "CUFFGUARD_VIEWER_PORT": "0"}
        self.env = {**os.environ, **base, **(env or {})}
        self.env = {k: v for k, v in self.env.items() if v != ""}  # "" in env: unset that variable
        self.lines: list[str] = []
        self.url = ""
        self.proc: subprocess.Popen[str] | None = None

    def start(self, timeout_s: float = 60.0) -> ServerProcess:
        cmd = [
            sys.executable,
            "-m",
            "app.cli",
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--data",
            str(self.data_dir),
            *self.args,
        ]
        self.proc = subprocess.Popen(
            cmd, cwd=REPO, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1
        )
        threading.Thread(target=self._drain, daemon=True).start()
        deadline = time.monotonic() + timeout_s
        try:
            while time.monotonic() < deadline:
                match = next((m for line in list(self.lines) if (m := _ADDRESS.search(line))), None)
                if match:
                    self.url = match.group(1)
                    try:  # the dashboard
                        if httpx.get(f"{self.url}/", timeout=5.0, verify=False).status_code == 200:
                            return self
                    except httpx.TransportError:  # not answering yet (a loaded machine): asked again until timeout_s
                        pass
                if self.proc.poll() is not None:
                    break
                time.sleep(0.05)
        except BaseException:
            self.stop()  # never left running behind a failed start (it outlived its test run, found under load)
            raise
        self.stop()
        raise RuntimeError("the server did not start:\n" + "".join(self.lines))

    def _drain(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    def stop(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)

    def kill(self) -> None:
        """SIGKILL: a crash, with no shutdown at all."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)

    def output(self) -> str:
        return "".join(self.lines)


def login(url: str, username: str = "clinician", password: str = ADMIN_PASSWORD) -> httpx.Client:
    """A client with the bearer token of `username`."""
    response = httpx.post(f"{url}/api/auth/token", data={"username": username, "password": password}, timeout=10.0)
    response.raise_for_status()
    token = response.json()["access_token"]
    return httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=30.0)


def patient_body(**overrides: object) -> dict[str, object]:
    body: dict[str, object] = {
        "name": "Test Patient",
        "upper_arm_length_m": 0.31,
        "body_mass_kg": 70.0,
        "affected_side": "left",
        "p_base_shoulder_m": [0.0, 0.9, 0.8],  # the demo patient's: the robot reaches every scenario's start
        "R_base_shoulder": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "notes": "created by the tests",
    }
    body.update(overrides)
    return body


def wait_status(api: httpx.Client, session_id: int, statuses: tuple[str, ...], timeout_s: float = 30.0) -> dict:
    """The session's record once its status is one of `statuses` (polled every 0.1 s); AssertionError after
    timeout_s, with the last record."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        row = api.get(f"/api/sessions/{session_id}").json()
        if row["status"] in statuses:
            return dict(row)
        time.sleep(0.1)
    raise AssertionError(f"session {session_id} is not {statuses}: {row}")


@contextmanager
def stopped_after(api: httpx.Client, session_id: int, timeout_s: float = 30.0) -> Iterator[int]:
    """Stop session `session_id` when the block ends, however it ends, and wait (timeout_s) until it has ended."""
    try:
        yield session_id
    finally:
        api.post(f"/api/sessions/{session_id}/stop")
        wait_status(api, session_id, ENDED, timeout_s)


@contextmanager
def running_session(api: httpx.Client, body: dict[str, object] = BUSY, timeout_s: float = 30.0) -> Iterator[int]:
    """A session of `body` (BUSY: the demo patient, simulated, 3600 s) created and started; stopped at the end of
    the block, however it ends, and waited for (timeout_s) until it has ended. Yields its id."""
    created = api.post("/api/sessions", json=body)
    assert created.status_code == 201, created.text
    session_id = int(created.json()["id"])
    started = api.post(f"/api/sessions/{session_id}/start")
    assert started.status_code == 200, started.text
    with stopped_after(api, session_id, timeout_s):
        yield session_id
