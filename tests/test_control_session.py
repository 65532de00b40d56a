"""Sessions end to end in the MuJoCo stand-in (faster than real time), on the demo maps at threshold 2.4:
outcomes (zero wrench while safe, torques toward the reference, bounded penetration, smooth torques), the safe
state on injected faults, commands while running, and a log that survives a kill."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from controller.backends.mujoco_backend import MujocoBackend
from controller.control.channel import Opener, new_key
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.log_reader import read_log, summarize
from controller.control.session import make_backend, run_session
from controller.control.telemetry import open_telemetry, send_command

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"
PROFILE = json.loads((DEMO / "patient.json").read_text())
KEY = new_key()  # the session key of these tests' commands and telemetry


def config(tmp_path: Path, **overrides: Any) -> SessionConfig:
    fields: dict[str, Any] = {
        "patient": PatientPlacement.from_profile(PROFILE, name="demo"),
        "maps_path": DEMO / "strainmaps.npz",
        "threshold": 2.4,
        "scenario": "exp3",
        "duration_s": 6.0,
        "rate_hz": 500.0,
        "realtime": False,
        "log_path": tmp_path / "session.mcap",
        "hold_s": 0.2,
    }
    fields.update(overrides)
    return SessionConfig(**fields)


def run(tmp_path: Path, **overrides: Any) -> tuple[Any, Any]:
    cfg = config(tmp_path, **overrides)
    outcome = run_session(cfg)
    return outcome, read_log(cfg.log_path)


@pytest.fixture(scope="module")
def exp3(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    """exp3 on the demo maps: it stays safe there (the demo zones lie outside the reachable region)."""
    return run(tmp_path_factory.mktemp("exp3"), scenario="exp3", duration_s=12.0)


SCENARIOS = {
    "exp1": {"mode": "fixed_ar", "mode_ar_deg": -90.0},
    "exp2": {"mode": "fixed_position", "mode_pe_deg": 60.0, "mode_se_deg": 40.0},
    "exp3": {"mode": "free"},
}


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def on_reference(request: pytest.FixtureRequest, baton_maps: Any, tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The thesis's experiments on the reference (BATON) maps, where their paths cross zones."""
    folder = tmp_path_factory.mktemp(request.param)
    maps_path = folder / "baton.npz"
    baton_maps.save(maps_path)
    return run(folder, maps_path=maps_path, scenario=request.param, duration_s=20.0, **SCENARIOS[request.param])


def test_session_runs_and_logs_every_tick(exp3: tuple[Any, Any]) -> None:
    outcome, log = exp3
    assert outcome.reason == "duration" and not outcome.safe_state
    assert not log.truncated
    n = len(log.messages["/shoulder/angles"])
    assert n >= 12.0 * 500 - 2
    for topic in ("/arm/actual", "/arm/reference", "/strain", "/safety", "/wrench", "/shoulder/torques"):
        assert len(log.messages[topic]) == n, topic
    assert len(log.messages["/joint_state"]) > n  # the final hold logs joints only
    assert log.metadata["session"]["maps_sha256"]
    assert "zones-v1.json" in log.attachments and "config.json" in log.attachments
    t = np.array([t for t, _ in log.messages["/shoulder/angles"]])
    assert np.all(np.diff(t) > 0) and t.dtype.kind == "i"  # integer nanoseconds, increasing


def test_the_log_opens_with_the_mcap_reader(exp3: tuple[Any, Any]) -> None:
    from mcap.reader import make_reader

    _, log = exp3
    with open(log.path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {channel.topic for channel in summary.channels.values()}
        counts = {topic: 0 for topic in topics}
        for _, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            assert isinstance(message.log_time, int)
    assert counts["/shoulder/angles"] == len(log.messages["/shoulder/angles"])
    assert {"/joint_state", "/safety", "/wrench", "/timing", "/events"} <= topics


def test_logged_messages_match_their_schemas(exp3: tuple[Any, Any]) -> None:
    from controller.control.messages import CHANNELS

    _, log = exp3
    for topic, model in CHANNELS.items():
        for _, message in log.messages.get(topic, [])[:50]:
            model.model_validate(message)


def test_wrench_is_zero_while_safe(exp3: tuple[Any, Any]) -> None:
    _, log = exp3
    unsafe = np.array([m["unsafe"] for _, m in log.messages["/safety"]])
    offset = log.field("/shoulder/angles", "reference") - log.field("/shoulder/angles", "actual")
    force = log.field("/wrench", "force")
    torque = log.field("/wrench", "torque")
    safe_settled = ~unsafe & np.all(offset == 0.0, axis=1)  # equal at the log's 1e-4 deg (log_precision)
    assert safe_settled.sum() > 100
    # an offset below the log's precision (5e-5 deg) leaves at most a few mN and mNm
    assert np.max(np.abs(force[safe_settled])) <= 0.01 and np.max(np.abs(torque[safe_settled])) <= 0.002


def test_guiding_torques_point_to_the_reference_and_penetration_is_bounded(on_reference: tuple[Any, Any]) -> None:
    _, log = on_reference
    error = log.field("/shoulder/angles", "reference") - log.field("/shoulder/angles", "actual")
    tau = log.field("/shoulder/torques", "tau")
    guided = np.linalg.norm(error, axis=1) > 0.5
    assert guided.sum() > 50, "the scenario should push into zones"
    projection = np.sum(tau[guided] * error[guided], axis=1)
    assert np.mean(projection > 0) > 0.95
    depth = np.linalg.norm(
        log.field("/shoulder/angles", "reference_raw") - log.field("/shoulder/angles", "actual"), axis=1
    )
    assert depth.max() < 20.0  # degrees, with a patient pulling at up to 15 Nm


def test_torques_change_smoothly(on_reference: tuple[Any, Any]) -> None:
    _, log = on_reference
    tau = log.field("/shoulder/torques", "tau")
    assert np.max(np.abs(np.diff(tau, axis=0))) < 0.3  # Nm per 2 ms tick (measured: 0.05 to 0.12)
    joint = log.field("/joint_state", "tau_cmd")
    assert np.max(np.abs(np.diff(joint, axis=0))) <= 500.0 * 0.002 + 1e-3  # the guard's rate limit (logged to 1e-3)


def test_summary_and_plot(on_reference: tuple[Any, Any], tmp_path: Path) -> None:
    from app.log_figure import plot_session

    _, log = on_reference
    s = summarize(log)
    assert s["complete"] and s["ticks"] >= 9998 and 19.5 < s["duration_s"] < 20.5
    assert 0 < s["fraction_unsafe"] < 1 and s["max_strain_percent"] > 0
    assert max(s["max_shoulder_torque_nm"].values()) > 0.1 and s["stop_reason"] == "duration"
    out = plot_session(log, tmp_path / "session.png")
    assert out.read_bytes()[:4] == b"\x89PNG"


class FaultyBackend:
    """A real MuJoCo backend with one fault injected after `after` ticks."""

    def __init__(self, inner: MujocoBackend, fault: str, after: int) -> None:
        self.inner, self.fault, self.after, self.n = inner, fault, after, 0
        self.dt = inner.dt

    def read_state(self) -> Any:
        st = self.inner.read_state()
        if self.fault == "nan" and self.n >= self.after:
            return st._replace(q=st.q * np.nan)
        if self.fault == "overflow" and self.n >= self.after:  # finite, but no robot moves that fast
            return st._replace(dq=np.full(7, 1e307))
        return st

    def send_command(self, tau: np.ndarray) -> None:
        self.inner.send_command(tau)

    def step(self) -> None:
        self.n += 1
        if self.fault == "lost" and self.n >= self.after:
            raise ConnectionError("robot connection lost")
        self.inner.step()

    def close(self) -> None:
        self.inner.close()

    def truth(self) -> dict[str, Any]:
        return self.inner.truth()


@pytest.mark.parametrize(
    ("fault", "reason"),
    [("nan", "non-finite robot state"), ("lost", "backend lost"), ("overflow", "out of range")],
)
def test_faults_enter_the_safe_state_and_the_log_is_closed(tmp_path: Path, fault: str, reason: str) -> None:
    cfg = config(tmp_path, duration_s=3.0)
    outcome = run_session(cfg, backend=FaultyBackend(make_backend(cfg), fault, after=300))
    assert outcome.safe_state and reason in outcome.reason
    log = read_log(cfg.log_path)
    assert not log.truncated
    events = [m for _, m in log.messages["/events"]]
    assert any(e["kind"] == "safe_state" and reason in e["reason"] for e in events)


def test_a_dead_log_writer_enters_the_safe_state(tmp_path: Path) -> None:
    import controller.control.session_log as session_log

    cfg = config(tmp_path, duration_s=5.0)
    logs: list[Any] = []
    original = session_log.SessionLog.__init__

    def keep(self: Any, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        logs.append(self)

    def on_tick(t_s: float, result: Any) -> None:
        if t_s >= 1.0 and logs and logs[0]._process.is_alive():
            os.kill(logs[0]._process.pid, signal.SIGKILL)
            logs[0]._process.join()

    session_log.SessionLog.__init__ = keep  # type: ignore[method-assign]
    try:
        outcome = run_session(cfg, on_tick=on_tick)
    finally:
        session_log.SessionLog.__init__ = original  # type: ignore[method-assign]
    assert outcome.safe_state and "session log failed" in outcome.reason
    assert outcome.duration_s < 2.5  # held and stopped soon after the writer died


@pytest.mark.exclusive_cpu  # real time: a busy neighbour adds misses of its own, and the 1.5 s bound is wall time
def test_deadline_misses_enter_the_safe_state(tmp_path: Path) -> None:
    cfg = config(tmp_path, realtime=True, duration_s=5.0, max_consecutive_misses=5)

    def slow(t_s: float, result: Any) -> None:
        if t_s > 0.5:
            time.sleep(0.004)  # two periods late every tick

    outcome = run_session(cfg, on_tick=slow)
    assert outcome.safe_state and "deadline" in outcome.reason
    assert outcome.duration_s < 1.5


@pytest.fixture
def swaps_taken(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The zone swaps the loop takes (the real ZoneSwapper, recorded), so that a simulated session can slow down
    until the zone helper process has answered instead of guessing its wall time."""
    import controller.control.loop as loop

    taken: list[Any] = []

    class RecordingSwapper(loop.ZoneSwapper):
        def take(self) -> Any:
            ready = super().take()
            if ready is not None:
                taken.append(ready)
            return ready

    monkeypatch.setattr(loop, "ZoneSwapper", RecordingSwapper)
    return taken


def test_commands_pause_resume_zones_and_stop_and_telemetry(tmp_path: Path, swaps_taken: list[Any]) -> None:
    import socket

    from controller.maps import StrainMapSet
    from controller.zones import compute_zones

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.setblocking(False)
    cfg = config(tmp_path, duration_s=20.0, command_port=port, telemetry_port=listener.getsockname()[1])
    zones = compute_zones(StrainMapSet.load(cfg.maps_path), 2.0).to_dict()
    plan = {
        0.5: {"command": "pause"},
        1.0: {"command": "resume"},
        1.5: {"command": "threshold", "threshold": 3.0},
        2.2: {"command": "zones", "zones": zones},
        2.6: {"command": "zones", "zones": {"format": "nonsense"}},
        3.0: {"command": "stop"},
    }
    sent: set[float] = set()
    received: list[dict[str, Any]] = []

    swaps_sent = 0

    def on_tick(t_s: float, result: Any) -> None:
        nonlocal swaps_sent
        if len(swaps_taken) < swaps_sent:  # the simulated session waits for the zone helper (~2 s the first time)
            time.sleep(0.01)
        for at, command in plan.items():
            if t_s >= at and at not in sent:
                sent.add(at)
                send_command(port, command, KEY)
                time.sleep(0.01)  # let the datagram arrive before the next tick
                swaps_sent += command["command"] in ("threshold", "zones")
        while True:
            try:
                message = open_telemetry(opener, listener.recv(65536))
            except BlockingIOError:
                break
            assert message is not None  # sealed with the session key
            received.append(message)

    opener = Opener(KEY, "telemetry")
    try:
        outcome = run_session(cfg, on_tick=on_tick, key=KEY)
    finally:
        listener.close()
    assert outcome.reason == "operator stop" and not outcome.safe_state
    assert 3.0 <= outcome.duration_s < 3.5
    log = read_log(cfg.log_path)
    kinds = [(m["kind"], m["reason"]) for _, m in log.messages["/events"]]
    assert ("command", "pause") in kinds and ("command", "resume") in kinds
    assert sum(k == "zones" for k, _ in kinds) == 2 and "zones-v3.json" in log.attachments
    assert any(k == "warning" and "refused" in r for k, r in kinds)  # the malformed zone set changed nothing
    versions = {m["zones_version"] for _, m in log.messages["/safety"]}
    assert versions == {1, 2, 3}
    times = [m["t"] for m in received if m["state"] == "running"]
    assert len(times) > 30 * 2.0  # telemetry at 30 Hz or more of session time while running
    paused = [m for m in received if m["state"] == "paused"]
    assert paused and "alpha" in paused[0]  # and while paused, the arm's angles
    assert {"alpha", "alpha_ref", "unsafe", "strain", "tau_shoulder"} <= set(received[0])


def _start_session(log_path: Path) -> subprocess.Popen[bytes]:
    command = [sys.executable, "-m", "app.cli", "session", "run", "--profile", "demo", "--scenario", "exp3",
               "--duration", "120", "--fast", "--rate", "500", "--log", str(log_path), "--quiet"]  # fmt: skip
    proc = subprocess.Popen(
        command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log_path.exists() or log_path.stat().st_size < 100_000):
        time.sleep(0.05)
    time.sleep(2.0)  # a few seconds into the session (simulated faster than real time: no deadline stop)
    return proc


@pytest.mark.parametrize("whole_group", [False, True])
def test_a_killed_session_leaves_a_readable_log(tmp_path: Path, whole_group: bool) -> None:
    log_path = tmp_path / "killed.mcap"
    proc = _start_session(log_path)
    try:
        if whole_group:  # the control process and its log writer both die at once
            os.killpg(proc.pid, signal.SIGKILL)
        else:  # the control process dies; its log writer finishes the file
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 30
        while not whole_group and time.monotonic() < deadline and read_log(log_path).truncated:
            time.sleep(0.2)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    log = read_log(log_path)
    assert log.truncated == whole_group  # complete unless the writer was killed too
    assert len(log.messages["/shoulder/angles"]) > 500  # more than a second of ticks survived
    assert summarize(log)["ticks"] > 500


def test_a_threshold_swap_while_guiding_does_not_jump_the_torque(
    baton_maps: Any, tmp_path: Path, swaps_taken: list[Any]
) -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    maps_path = tmp_path / "baton.npz"
    baton_maps.save(maps_path)
    cfg = config(tmp_path, maps_path=maps_path, scenario="exp3", duration_s=5.0, command_port=port)
    state = {"sent": False}

    def on_tick(t_s: float, result: Any) -> None:
        if state["sent"] and not swaps_taken:
            time.sleep(0.01)  # the zone helper starts and builds the field; the simulation waits
        if t_s >= 2.2 and not state["sent"]:  # exp3 is guided from about 1.8 s to 7.5 s on these maps
            state["sent"] = True
            send_command(port, {"command": "threshold", "threshold": 2.2}, KEY)
            time.sleep(0.01)

    run_session(cfg, on_tick=on_tick, key=KEY)
    log = read_log(cfg.log_path)
    version = np.array([m["zones_version"] for _, m in log.messages["/safety"]])
    unsafe = np.array([m["unsafe"] for _, m in log.messages["/safety"]])
    k = int(np.argmax(version == 2))
    assert k > 0 and unsafe[k - 1] and unsafe[k]  # swapped in while guiding
    tau = log.field("/shoulder/torques", "tau")
    assert np.max(np.abs(np.diff(tau[k - 50 : k + 200], axis=0))) < 0.3  # Nm per tick around the swap


def test_the_session_keeps_the_patients_range_of_motion(tmp_path: Path) -> None:
    # exp3 sweeps AR from -62 to -34 and back: a range of motion up to AR -50 holds it there
    outcome, log = run(tmp_path, scenario="exp3", duration_s=6.0, rom_ar_deg=(-90.0, -50.0))
    assert not outcome.safe_state
    field_reference = log.field("/shoulder/angles", "reference_raw")
    actual = log.field("/shoulder/angles", "actual")
    outside = np.array([m["outside_rom"] for _, m in log.messages["/safety"]])
    assert np.all(field_reference[:, 0] <= -50.0)  # the field never asks for more
    assert outside.any() and np.max(actual[:, 0]) < -40.0  # held back by 30 Nm/rad against a 15 Nm pull (-43.9)
    with pytest.raises(ValueError, match="range of motion"):
        config(tmp_path, rom_se_deg=(90.0, 10.0))
