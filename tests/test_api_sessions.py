"""Sessions against a real server: create one for the demo patient, start it, follow its live telemetry over
the WebSocket, pause, resume, stop, download the MCAP log and read it with the mcap library, the summary;
one active session per robot; bad inputs; roles; maps in use."""

from __future__ import annotations

import io
import json
import time
from typing import Any

import httpx
import pytest
from api_server import ENDED, ServerProcess, login, stopped_after, wait_status  # wait_status: imported from here too
from mcap.reader import make_reader
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

pytest_plugins = ("conftest_api",)

FIELDS = {"t", "state", "alpha", "alpha_ref", "unsafe", "map_index", "strain", "tau_shoulder", "force"}
# 200 Hz (the thesis's rate) rather than 500: real time on a shared 2-CPU runner, and the deadline budget
# (1 % of ticks late by half a period) is what a loaded machine breaks first
DEMO = {"patient_id": 1, "scenario": "exp3", "realtime": True, "duration_s": 8.0, "rate_hz": 200.0}


def token_of(client: httpx.Client) -> str:
    return client.headers["Authorization"].removeprefix("Bearer ")


def live_url(server: ServerProcess, session_id: int, token: str) -> str:
    return server.url.replace("http://", "ws://") + f"/api/sessions/{session_id}/live?token={token}"


def receive(ws: Any, until: Any, timeout_s: float = 20.0, first_timeout_s: float = 30.0) -> list[dict[str, Any]]:
    """Messages until until(messages) holds, within timeout_s after the first; the first within first_timeout_s
    (a session just started: its control process imports, loads the maps, computes the zones and starts its log
    writer and zone helper before the first tick, 10 s and more on a loaded machine with two test workers)."""
    out: list[dict[str, Any]] = [json.loads(ws.recv(timeout=first_timeout_s))] if not until([]) else []
    deadline = time.monotonic() + timeout_s
    while not until(out):
        assert time.monotonic() < deadline, f"{len(out)} messages, the last {out[-1:]}"
        out.append(json.loads(ws.recv(timeout=10)))
    return out


def live_two_seconds(api: httpx.Client, server: ServerProcess) -> tuple[int, list[dict[str, Any]], float]:
    """A real-time session started with a WebSocket open, and its first 2 s of telemetry. A loaded machine can
    put a real-time session in the safe state for deadline misses (the controller's budget); then another try."""
    for _ in range(3):
        sid = api.post("/api/sessions", json=DEMO).json()["id"]
        with connect(live_url(server, sid, token_of(api)), open_timeout=10) as ws:  # connected before the start
            started = api.post(f"/api/sessions/{sid}/start")
            assert started.status_code == 200 and started.json()["status"] == "running", started.text
            assert api.post(f"/api/sessions/{sid}/start").status_code == 409  # already running
            try:
                t_first = receive(ws, lambda m: len(m) >= 1)[0]["t"]
                t0 = time.monotonic()
                messages = receive(ws, lambda m, t1=t_first: m and m[-1]["t"] - t1 >= 2.0)
                return sid, messages, time.monotonic() - t0
            except ConnectionClosed:
                ended = wait_status(api, sid, ("finished", "failed", "safe_state"))
                assert ended["reason"].startswith("deadline"), ended
    raise AssertionError("the machine is too loaded for a real-time session")


@pytest.mark.exclusive_cpu  # a real-time session (its deadlines) and messages per wall-clock second
def test_live_telemetry_of_a_real_time_session(api: httpx.Client, server: ServerProcess) -> None:
    sid, messages, wall = live_two_seconds(api, server)
    assert FIELDS <= set(messages[0]) and len(messages[0]["alpha"]) == 3 and messages[0]["state"] == "running"
    assert (len(messages) - 1) / (messages[-1]["t"] - messages[0]["t"]) >= 30  # per second of session
    assert (len(messages) - 1) / wall >= 30  # and of wall time (real time)
    api.post(f"/api/sessions/{sid}/stop")
    done = wait_status(api, sid, ("finished", "failed", "safe_state"))
    assert done["status"] in ("finished", "safe_state") and done["exit_code"] in (0, 3), done


def test_one_active_session_per_robot(api: httpx.Client, server: ServerProcess) -> None:
    """While a session runs, no other starts on its robot; once it has ended, one can. The running session is
    simulated (no deadlines, 600 s), so it is surely still running when the second one is started."""
    first = api.post("/api/sessions", json={**DEMO, "realtime": False, "duration_s": 600.0}).json()
    with stopped_after(api, first["id"]):
        started = api.post(f"/api/sessions/{first['id']}/start")
        assert started.status_code == 200 and started.json()["status"] == "running", started.text
        other = api.post("/api/sessions", json={**DEMO, "realtime": False, "duration_s": 1.0}).json()
        busy = api.post(f"/api/sessions/{other['id']}/start")
        assert busy.status_code == 409 and "robot" in busy.json()["detail"]
        assert api.get(f"/api/sessions/{first['id']}").json()["status"] == "running"  # it was busy, not ended
    assert api.post(f"/api/sessions/{other['id']}/start").json()["status"] == "running"
    assert wait_status(api, other["id"], ("finished", "failed", "safe_state"))["status"] == "finished"


# the new zones within 10 s of wall time: the zone helper computes them, slowed by a busy neighbour (this wait failed
# in both full runs on 2 workers, load 8-14)
@pytest.mark.exclusive_cpu
def test_pause_resume_stop_log_and_summary(api: httpx.Client, server: ServerProcess) -> None:
    # simulated as fast as it goes (no deadlines), long enough to be paused, resumed and stopped
    session = api.post("/api/sessions", json={**DEMO, "realtime": False, "duration_s": 600.0}).json()
    sid = session["id"]
    assert session["status"] == "created" and session["map_id"] is not None
    assert session["threshold"]["overall_percent"] == 2.4  # the demo patient's
    with stopped_after(api, sid), connect(live_url(server, sid, token_of(api)), open_timeout=10) as ws:
        assert api.post(f"/api/sessions/{sid}/start").json()["status"] == "running"
        before = receive(ws, lambda m: len(m) >= 20)
        assert api.post(f"/api/sessions/{sid}/pause").json()["status"] == "paused"
        assert api.post(f"/api/sessions/{sid}/pause").status_code == 409
        # the control process holds the pose; its telemetry goes on, marked paused, with the arm's angles
        before += receive(ws, lambda m: m and m[-1]["state"] == "paused", timeout_s=10)
        paused = receive(ws, lambda m: len(m) >= 3, timeout_s=10)
        assert all(m["state"] == "paused" and len(m["alpha"]) == 3 for m in paused)
        assert api.post(f"/api/sessions/{sid}/resume").json()["status"] == "running"
        receive(ws, lambda m: m and m[-1]["state"] == "running", timeout_s=10)
        resumed = receive(ws, lambda m: len(m) >= 5, timeout_s=10)
        assert resumed[-1]["state"] == "running" and resumed[0]["t"] > paused[-1]["t"]
        assert api.get(f"/api/sessions/{sid}").json()["unresponsive"] is False
        # raised (fewer zones): a lowered one can leave the closest safe pose far away, and the guard then ends the
        # session on joint speeds (docs/control.md, "a far safe pose"; seen at 1.2 % in 1 of 2 runs), which is
        # not what this test is about (test_web's live view covers a lowered one)
        changed = api.put(f"/api/sessions/{sid}/threshold", json={"overall_percent": 3.0})
        assert changed.status_code == 200 and changed.json()["threshold"]["overall_percent"] == 3.0, changed.text
        receive(ws, lambda m: m and m[-1]["zones_version"] == 2, timeout_s=10)  # the new zones swapped in
        partial = api.get(f"/api/sessions/{sid}/summary")  # of the log so far
        assert partial.status_code == 200 and partial.json()["complete"] is False, partial.text
        assert api.post(f"/api/sessions/{sid}/stop").json()["status"] == "stopping"
        with pytest.raises(ConnectionClosed):  # closed by the server once the session has ended
            receive(ws, lambda m: False, timeout_s=30)
    done = wait_status(api, sid, ENDED)
    assert done["status"] == "finished" and done["reason"] == "operator stop" and done["exit_code"] == 0, done
    assert done["finished_at"] > done["started_at"]

    log = api.get(f"/api/sessions/{sid}/log")
    assert log.status_code == 200 and log.headers["content-type"] == "application/octet-stream"
    assert f'filename="session-{sid}.mcap"' in log.headers["content-disposition"]
    reader = make_reader(io.BytesIO(log.content))
    topics = {channel.topic for _, channel, _ in reader.iter_messages(topics=["/events", "/safety"])}
    assert topics == {"/events", "/safety"}
    assert "session" in {m.name for m in reader.iter_metadata()}

    summary = api.get(f"/api/sessions/{sid}/summary").json()
    assert summary["complete"] and summary["stop_reason"] == "operator stop" and summary["ticks"] > 100
    assert summary["file"] == f"session-{sid}.mcap"
    listed = {s["id"]: s for s in api.get("/api/sessions").json()}
    assert listed[sid]["summary"]["ticks"] == summary["ticks"]
    assert api.post(f"/api/sessions/{sid}/start").status_code == 409  # a session runs once
    assert api.put(f"/api/sessions/{sid}/threshold", json={"overall_percent": 2.0}).status_code == 409


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"mode": "fixed_ar"}, "mode_ar_deg"),
        ({"mode": "fixed_position", "mode_pe_deg": 60}, "mode_se_deg"),
        ({"backend": "fri"}, "backend"),
        ({"backend": "ros"}, "backend"),
        ({"rate_hz": 50}, "rate_hz"),
        ({"duration_s": -1}, "duration_s"),
        ({"scenario": "../../etc/passwd"}, "scenario"),
        ({"stiffness": {"k_high_pos": 1e6}}, "k_high_pos"),
        ({"threshold": {"overall_percent": 0}}, "overall_percent"),
        ({"mode_ar_deg": 500}, "mode_ar_deg"),
        ({"log_path": "/tmp/x.mcap"}, "log_path"),  # no paths from users
    ],
)
def test_bad_session_requests_get_422_naming_the_field(api: httpx.Client, body: dict, field: str) -> None:
    before = len(api.get("/api/sessions").json())
    r = api.post("/api/sessions", json={**DEMO, **body})
    assert r.status_code == 422, r.text
    assert field in json.dumps(r.json()["detail"]), r.text
    if body.get("backend") == "fri":
        assert "no robot over FRI" in r.text  # this server has none (tests/test_fri_session.py: one that has)
    assert len(api.get("/api/sessions").json()) == before  # nothing stored


def test_unknown_patient_maps_and_session(api: httpx.Client, patient: dict) -> None:
    assert api.post("/api/sessions", json={**DEMO, "patient_id": 999999}).status_code == 404
    assert api.post("/api/sessions", json={**DEMO, "patient_id": patient["id"]}).status_code == 404  # no maps
    assert api.post("/api/sessions", json={**DEMO, "map_id": 999999}).status_code == 404
    assert api.get("/api/sessions/999999").status_code == 404
    assert api.post("/api/sessions/999999/start").status_code == 404
    assert api.get("/api/sessions", params={"patient_id": 2**70}).status_code == 422
    assert api.get("/api/sessions", params={"patient_id": patient["id"]}).json() == []


def test_maps_in_use_cannot_be_deleted(api: httpx.Client, patient_with_maps: tuple[dict, dict]) -> None:
    patient, maps = patient_with_maps
    api.put(f"/api/patients/{patient['id']}/threshold", json={"overall_percent": 2.4})
    r = api.post("/api/sessions", json={**DEMO, "patient_id": patient["id"]})
    assert r.status_code == 201 and r.json()["map_id"] == maps["id"]
    deleted = api.delete(f"/api/patients/{patient['id']}/maps/{maps['id']}")
    assert deleted.status_code == 409 and f"session {r.json()['id']}" in deleted.text


def test_roles(api: httpx.Client, server: ServerProcess, patient_with_maps: tuple[dict, dict]) -> None:
    own = api.post("/api/sessions", json=DEMO).json()
    patient, _ = patient_with_maps
    other = api.post("/api/sessions", json={**DEMO, "patient_id": patient["id"], "threshold": {"overall_percent": 3}})
    assert other.status_code == 201, other.text
    for name, role, pid in (("sespat", "patient", 1), ("sessvc", "service", None)):
        api.post(
            "/api/users", json={"username": name, "password": "long-enough-password", "role": role, "patient_id": pid}
        )
    with login(server.url, "sespat", "long-enough-password") as c:
        assert c.get(f"/api/sessions/{own['id']}").status_code == 200
        assert c.get(f"/api/sessions/{own['id']}/summary").status_code == 409  # its own; no log yet
        assert c.get(f"/api/sessions/{other.json()['id']}").status_code == 403
        assert c.get(f"/api/sessions/{other.json()['id']}/summary").status_code == 403
        with pytest.raises(InvalidStatus):
            connect(live_url(server, other.json()["id"], token_of(c)), open_timeout=10)
        listed = c.get("/api/sessions")  # a patient's landing page: its own sessions, no one else's
        assert listed.status_code == 200 and {row["patient_id"] for row in listed.json()} == {1}, listed.text
        assert c.get("/api/sessions", params={"patient_id": patient["id"]}).status_code == 403
        sid = own["id"]
        forbidden = (("POST", "/api/sessions"), ("GET", f"/api/sessions/{sid}/log"),
                     ("POST", f"/api/sessions/{sid}/start"), ("POST", f"/api/sessions/{sid}/stop"),
                     ("PUT", f"/api/sessions/{sid}/threshold"))  # fmt: skip
        for method, path in forbidden:
            assert c.request(method, path, json=DEMO).status_code == 403, (method, path)
    with login(server.url, "sessvc", "long-enough-password") as c:
        assert c.post("/api/sessions", json=DEMO).status_code == 201
        assert c.get("/api/sessions").status_code == 200
    sid = own["id"]
    for method, path in (("GET", "/api/sessions"), ("POST", "/api/sessions"), ("GET", f"/api/sessions/{sid}"),
                         ("POST", f"/api/sessions/{sid}/start"), ("GET", f"/api/sessions/{sid}/summary"),
                         ("GET", f"/api/sessions/{sid}/log")):  # fmt: skip
        assert httpx.request(method, server.url + path).status_code == 401, (method, path)
    for query in ("", "?token=garbage"):
        with pytest.raises(InvalidStatus):
            connect(server.url.replace("http://", "ws://") + f"/api/sessions/{sid}/live{query}", open_timeout=10)
    for bad in (2**70, 999999):
        with pytest.raises(InvalidStatus):
            connect(live_url(server, bad, token_of(api)), open_timeout=10)


def test_a_stop_right_after_the_start_is_not_lost(api: httpx.Client) -> None:
    # the command socket exists before the control process does (the server binds it, the process inherits
    # it): a stop sent while the process still imports its modules waits for it
    sid = api.post("/api/sessions", json={**DEMO, "realtime": False, "duration_s": 600.0}).json()["id"]
    assert api.post(f"/api/sessions/{sid}/start").json()["status"] == "running"
    assert api.post(f"/api/sessions/{sid}/stop").json()["status"] == "stopping"
    done = wait_status(api, sid, ("finished", "failed", "safe_state"), timeout_s=20.0)
    assert done["status"] == "finished" and done["reason"] == "operator stop", done
    assert done["summary"]["duration_s"] < 5.0  # stopped at its first ticks, not after 600 s
