"""Whole FRI sessions over real UDP on loopback: `cuffguard session run --backend fri` (the client) and
`cuffguard fri emulate` (the robot side, backed by the MuJoCo stand-in) in separate processes.

A clean session ends normally with a complete log holding a simulated session's topics and the link's
(/robot/link); every fault the emulator can inject ends as it must (survived and counted, or the safe state with its
reason in the log and the outcome, never a hang); a FRI session has the outcomes of the same scenario on the direct
MuJoCo backend; a session started through the server's API on its FRI robot entry runs against the emulator.

Timing on a shared, loaded machine: a 4 ms send period (250 Hz), the emulator under SCHED_FIFO where permitted (a
robot controller is a real-time system; the client runs under it anyway), and a silence of 25 periods (100 ms) as
the client's timeout (5 by default): the faults are injected, not left to the machine's load.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest
from api_server import ServerProcess, login

from controller.control.log_reader import read_log, summarize

pytest_plugins = ("conftest_api",)
# real-time FRI sessions over UDP at a 4 ms send period, the emulator under SCHED_FIFO: alone on the cores
pytestmark = pytest.mark.exclusive_cpu

REPO = Path(__file__).resolve().parents[1]
PERIOD_MS = 4
TIMEOUT_PERIODS = 25
FAULT_AT_S = 3.0  # emulator time: the client commands by then (it connects within ~1 s of the emulator's start)


def free_udp_port() -> int:
    """A free UDP port below the kernel's ephemeral range (32768 and up on Linux), like FRI's 30200: a port the
    kernel handed out (bind to 0) and freed again can be handed to the next socket bound to 0, e.g. the server's
    session command socket, and the FRI client's bind then fails with EADDRINUSE (seen once in CI's run)."""
    for port in random.sample(range(20000, 32000), 200):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("", port))
            except OSError:
                continue
            return port
    raise RuntimeError("no free UDP port in 20000..32000")


def _robot_priority() -> None:  # in the emulator's process, before it runs
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(40))


def start_emulator(port: int, duration_s: float, *flags: str, scenario: str = "exp3") -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "app.cli", "fri", "emulate", "--client", f"127.0.0.1:{port}", "--duration",
           str(duration_s), "--send-period-ms", str(PERIOD_MS), "--scenario", scenario, "--json", *flags]  # fmt: skip
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_robot_priority)  # fmt: skip


def wait_for(path: Path, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        assert time.monotonic() < deadline, f"{path} was not created within {timeout_s:g} s"
        time.sleep(0.05)


def wait_listening(pid: int, log_path: Path, timeout_s: float = 120.0) -> None:
    """Until the control process waits for the robot: its log exists and it runs under SCHED_FIFO (it enters it
    right before its loop, whose first read waits for the robot); where real-time scheduling is not permitted,
    3 s after the log appears."""
    wait_for(log_path, timeout_s)
    deadline = time.monotonic() + timeout_s
    try:
        while os.sched_getscheduler(pid) & ~os.SCHED_RESET_ON_FORK != os.SCHED_FIFO:
            assert time.monotonic() < deadline, "the control process did not start its loop"
            time.sleep(0.05)
        time.sleep(0.2)
    except (OSError, AttributeError):  # gone, or no sched_getscheduler here
        time.sleep(3.0)


def control_pid(data_dir: Path, session_id: int) -> int:
    """The pid of the server's control process of a session (python -m controller.control --config .../ID.json)."""
    config = f"{session_id}.json"
    for _ in range(600):
        for proc in (p for p in Path("/proc").iterdir() if p.name.isdigit()):
            with contextlib.suppress(OSError):
                args = (proc / "cmdline").read_bytes().split(b"\0")
                if b"controller.control" in args and any(a.endswith(config.encode()) for a in args):
                    if str(data_dir).encode() in b" ".join(args):
                        return int(proc.name)
        time.sleep(0.1)
    raise AssertionError(f"no control process for session {session_id}")


class Run(NamedTuple):
    returncode: int
    output: str  # the client's last line: how the session ended
    emulator: dict[str, Any]  # its report
    log: Any  # SessionLogData
    summary: dict[str, Any]


def fri_session(
    tmp_path: Path, duration_s: float, *faults: str, scenario: str = "exp3", flags: tuple[str, ...] = ()
) -> Run:
    """A FRI session of duration_s against the emulator with `faults` (stopped by SIGINT when the client is done);
    `flags`: more `session run` flags."""
    port, log_path = free_udp_port(), tmp_path / "fri.mcap"
    cmd = [sys.executable, "-m", "app.cli", "session", "run", "--backend", "fri", "--fri-port", str(port),
           "--robot-host", "127.0.0.1", "--send-period-ms", str(PERIOD_MS), "--fri-timeout-periods",
           str(TIMEOUT_PERIODS), "--profile", "demo", "--duration", str(duration_s), "--log", str(log_path),
           "--quiet", *flags]  # fmt: skip
    client = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    emulator = None
    try:
        wait_listening(client.pid, log_path)
        emulator = start_emulator(port, duration_s + 60.0, *faults, scenario=scenario)
        output, _ = client.communicate(timeout=duration_s + 60)
        emulator.send_signal(signal.SIGINT)  # the client is done: the emulator's report of what ran
        report, err = emulator.communicate(timeout=30)
        assert emulator.returncode == 0, err
    finally:
        for proc in (client, emulator):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    log = read_log(log_path)
    return Run(client.returncode, output.strip().splitlines()[-1], json.loads(report), log, summarize(log))


def link(run: Run) -> list[dict[str, Any]]:
    return [m for _, m in run.log.messages.get("/robot/link", [])]


def events(run: Run, kind: str) -> list[dict[str, Any]]:
    return [m for _, m in run.log.messages["/events"] if m["kind"] == kind]


def assert_complete(run: Run) -> None:
    assert not run.log.truncated and run.summary["complete"], run.summary
    assert events(run, "start") and events(run, "stop")
    assert any(m["session_state"] == "COMMANDING_ACTIVE" for m in link(run)), "it never commanded"


@pytest.fixture(scope="module")
def simulated_topics(tmp_path_factory: pytest.TempPathFactory) -> set[str]:
    """The topics of a session on the direct MuJoCo backend (1 s, as fast as it goes)."""
    log_path = tmp_path_factory.mktemp("sim") / "sim.mcap"
    cmd = [sys.executable, "-m", "app.cli", "session", "run", "--profile", "demo", "--duration", "1", "--fast",
           "--log", str(log_path), "--quiet"]  # fmt: skip
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, timeout=120)
    return {topic for topic, messages in read_log(log_path).messages.items() if messages}


def test_a_clean_session_ends_normally_with_a_complete_log(tmp_path: Path, simulated_topics: set[str]) -> None:
    run = fri_session(tmp_path, 4.0)
    assert run.returncode == 0 and "session ended (duration)" in run.output, run.output
    assert_complete(run)
    topics = {topic for topic, messages in run.log.messages.items() if messages}
    assert topics == (simulated_topics - {"/patient/truth"}) | {"/robot/link"}  # no simulation truth on a robot
    last = link(run)[-1]
    assert last["quality"] in ("GOOD", "EXCELLENT") and last["safety_state"] == "NORMAL"
    assert last["lost"] == 0 and last["refused"] == 0
    assert run.log.metadata["session"]["backend"] == "fri"
    assert run.summary["duration_s"] == pytest.approx(4.0, abs=0.05)  # on the robot's clock
    assert run.emulator["torques_applied"] > 0.9 * 4.0 / (PERIOD_MS * 1e-3)


@pytest.mark.parametrize(
    ("flags", "counter"),
    [
        (("--loss", "1", "--fault-seed", "3"), "lost"),
        (("--duplicate", "5", "--delay-ms", "1", "--jitter-ms", "0.5"), "duplicates"),  # and delays within the period
        (("--reorder", "2"), "out_of_order"),
    ],
)
def test_short_losses_and_delays_are_survived_and_counted(tmp_path: Path, flags: tuple[str, ...], counter: str) -> None:
    run = fri_session(tmp_path, 4.0, *flags)
    assert run.returncode == 0 and "session ended (duration)" in run.output, (run.output, run.emulator)
    assert_complete(run)
    assert link(run)[-1][counter] > 0, link(run)[-1]


@pytest.mark.parametrize(
    ("flag", "reason"),
    [
        ("--cut-at", "FRI timeout"),
        ("--quality-drop-at", "FRI quality: the connection quality fell to POOR"),
        ("--wrong-id-at", "FRI wrong_identifier"),
        ("--garbage-at", "FRI undecodable"),
        ("--idle-at", "FRI session_state: the robot left COMMANDING_ACTIVE for IDLE"),
        ("--safety-stop-at", "FRI safety_state: the robot reports STOP_LEVEL_1"),
    ],
)
def test_a_fault_ends_in_the_safe_state_with_its_reason(tmp_path: Path, flag: str, reason: str) -> None:
    run = fri_session(tmp_path, 30.0, flag, str(FAULT_AT_S))
    assert run.returncode == 3 and "SAFE STATE" in run.output and reason in run.output, run.output
    assert_complete(run)
    safe = events(run, "safe_state")
    assert len(safe) == 1 and reason in safe[0]["reason"], safe
    assert reason in run.summary["stop_reason"]
    assert run.summary["duration_s"] < 30.0 - 20.0  # it stopped at the fault, not at the end


def test_a_fri_session_has_the_outcomes_of_the_direct_backend(tmp_path: Path) -> None:
    """exp3 over FRI and on the direct MuJoCo backend at the same rate: the same unsafe fraction within a few
    percent and the same torque bounds (the guard's limit, and the guiding torque's peak within 30 %). The same law
    on both: the emulator's joints are the stand-in's, so their friction is known (a FRI session's default is none)."""
    from controller.robot.description import JOINT_DAMPING, JOINT_FRICTION

    fri = fri_session(tmp_path, 10.0, flags=("--joint-friction", f"{JOINT_DAMPING},{JOINT_FRICTION}"))
    assert fri.returncode == 0, fri.output
    direct_log = tmp_path / "direct.mcap"
    cmd = [sys.executable, "-m", "app.cli", "session", "run", "--profile", "demo", "--scenario", "exp3", "--duration",
           "10", "--rate", str(1000 / PERIOD_MS), "--fast", "--log", str(direct_log), "--quiet"]  # fmt: skip
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, timeout=300)
    direct = summarize(read_log(direct_log))
    assert abs(fri.summary["fraction_unsafe"] - direct["fraction_unsafe"]) <= 0.05, (fri.summary, direct)
    tau_fri = np.abs(fri.log.field("/joint_state", "tau_cmd")).max(axis=0)
    tau_direct = np.abs(read_log(direct_log).field("/joint_state", "tau_cmd")).max(axis=0)
    from controller.robot import TAU_MAX

    assert (tau_fri <= 0.5 * TAU_MAX + 1e-9).all() and (tau_direct <= 0.5 * TAU_MAX + 1e-9).all()
    np.testing.assert_allclose(tau_fri, tau_direct, rtol=0.3, atol=1.0)


@pytest.fixture
def fri_server(tmp_path: Path) -> Iterator[tuple[ServerProcess, int]]:
    port = free_udp_port()
    env = {"CUFFGUARD_FRI_ROBOT": f"127.0.0.1:{port}", "CUFFGUARD_FRI_SEND_PERIOD_MS": str(PERIOD_MS)}
    server = ServerProcess(tmp_path / "data", env=env).start()
    try:
        yield server, port
    finally:
        server.stop()


def test_a_session_through_the_api_on_the_fri_robot(fri_server: tuple[ServerProcess, int]) -> None:
    server, port = fri_server
    api = login(server.url)
    options = api.get("/api/options").json()
    assert options["backends"] == ["mujoco", "fri"]
    assert options["fri_robot"] == {"robot_host": "127.0.0.1", "port": port, "send_period_ms": PERIOD_MS}
    refused = api.post("/api/sessions", json={"patient_id": 1, "backend": "fri", "scenario": "exp3"})
    assert refused.status_code == 422 and "scenario" in refused.text
    created = api.post("/api/sessions", json={"patient_id": 1, "backend": "fri", "duration_s": 4.0})
    assert created.status_code == 201, created.text
    session = created.json()
    assert session["robot"] == f"fri 127.0.0.1:{port}"
    sid = session["id"]
    assert api.post(f"/api/sessions/{sid}/start").json()["status"] == "running"
    wait_listening(control_pid(server.data_dir, sid), server.data_dir / "sessions" / f"{sid}.mcap")
    emulator = start_emulator(port, 60.0)
    try:
        deadline = time.monotonic() + 60
        while (row := api.get(f"/api/sessions/{sid}").json())["status"] not in ("finished", "failed", "safe_state"):
            assert time.monotonic() < deadline, row
            time.sleep(0.2)
        assert row["status"] == "finished" and row["reason"] == "duration", (row["status"], row["reason"])
        summary = api.get(f"/api/sessions/{sid}/summary").json()
        assert summary["complete"] and summary["duration_s"] == pytest.approx(4.0, abs=0.05)
    finally:
        emulator.kill()
        emulator.wait()
    log_path = server.data_dir / "sessions" / f"{sid}.mcap"
    assert [m for _, m in read_log(log_path).messages["/robot/link"]][-1]["session_state"] == "COMMANDING_ACTIVE"
