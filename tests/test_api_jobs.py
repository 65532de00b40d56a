"""Strain-map generation jobs against a real server: the built-in OpenSim model on small grids, progress,
cancel, bad requests, roles, and a job interrupted by a server restart resumes and finishes."""

from __future__ import annotations

import contextlib
import json
import sqlite3
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from api_server import ServerProcess, login
from websockets.exceptions import ConnectionClosedOK, InvalidStatus
from websockets.sync.client import connect

pytest_plugins = ("conftest_api",)

TINY = {
    "ar": {"start_deg": -10, "stop_deg": 10, "step_deg": 10},
    "pe": {"start_deg": 0, "stop_deg": 40, "step_deg": 20},
    "se": {"start_deg": 20, "stop_deg": 60, "step_deg": 20},
}
LONG = {  # ~19000 poses: tens of seconds, cancelled long before
    "ar": {"start_deg": -90, "stop_deg": 90, "step_deg": 4},
    "pe": {"start_deg": -20, "stop_deg": 156, "step_deg": 8},
    "se": {"start_deg": 0, "stop_deg": 136, "step_deg": 8},
}
MEDIUM = {  # 46 x 9 x 8 poses: a few seconds, so that the restart comes mid-job
    **LONG,
    "pe": {"start_deg": 0, "stop_deg": 160, "step_deg": 20},
    "se": {"start_deg": 0, "stop_deg": 140, "step_deg": 20},
}


def wait_for(api: httpx.Client, job_id: int, done: Any, timeout_s: float = 60.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = api.get(f"/api/jobs/{job_id}").json()
        if done(job):
            return dict(job)
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} did not get there: {job}")


def finished(job: dict[str, Any]) -> bool:
    return job["status"] in ("succeeded", "failed", "cancelled")


def follow(server: ServerProcess, job_id: int, token: str) -> list[dict[str, Any]]:
    """Every state the live WebSocket sends until it closes."""
    url = server.url.replace("http://", "ws://") + f"/api/jobs/{job_id}/live?token={token}"
    states = []
    with connect(url, open_timeout=10) as ws:
        with contextlib.suppress(ConnectionClosedOK):
            while True:
                states.append(json.loads(ws.recv(timeout=60)))
    return states


def test_generate_maps_then_zones(api: httpx.Client, server: ServerProcess, patient: dict[str, Any]) -> None:
    pid = patient["id"]
    r = api.post(f"/api/patients/{pid}/maps/generate", json={**TINY, "activations": [0.0, 0.5]})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] == "queued" and job["progress_total"] == 27 * 2
    assert job["request"]["upper_arm_length_m"] == patient["upper_arm_length_m"]
    token = api.headers["Authorization"].removeprefix("Bearer ")
    states = follow(server, job["id"], token)
    assert token not in server.output() and "token=[redacted]" in server.output()  # not in the logs
    assert states[-1]["status"] == "succeeded" and len(states) >= 2
    assert [s["progress_done"] for s in states] == sorted(s["progress_done"] for s in states)
    job = wait_for(api, job["id"], finished)
    assert job["status"] == "succeeded", job
    assert job["progress"] == 1.0 and job["result_map_id"] is not None
    maps = api.get(f"/api/patients/{pid}/maps/{job['result_map_id']}").json()
    assert [lv["activation"] for lv in maps["levels"]] == [0.0, 0.5] and maps["levels"][0]["source"] == "opensim"
    assert maps["grid"]["ar"]["count"] == 3
    zones = api.get(f"/api/patients/{pid}/zones", params={"threshold": 1.0, "activation": 0.5})
    assert zones.status_code == 200, zones.text
    assert api.get(f"/api/patients/{pid}/zones", params={"threshold": 1.0}).status_code == 422  # which level?
    assert [j["id"] for j in api.get(f"/api/patients/{pid}/jobs").json()] == [job["id"]]


def test_cancel_running_and_queued_jobs(api: httpx.Client, patient: dict[str, Any]) -> None:
    pid = patient["id"]
    long_job = api.post(f"/api/patients/{pid}/maps/generate", json=LONG).json()
    queued = api.post(f"/api/patients/{pid}/maps/generate", json=TINY).json()
    wait_for(api, long_job["id"], lambda j: j["status"] == "running" and j["progress_done"] > 0)
    r = api.post(f"/api/jobs/{queued['id']}/cancel")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert api.post(f"/api/jobs/{long_job['id']}/cancel").status_code == 200
    job = wait_for(api, long_job["id"], finished, timeout_s=20)
    assert job["status"] == "cancelled" and 0 < job["progress_done"] < job["progress_total"]
    assert api.post(f"/api/jobs/{long_job['id']}/cancel").status_code == 409
    assert api.get(f"/api/patients/{pid}/maps").json() == []
    assert api.get(f"/api/jobs/{queued['id']}").json()["status"] == "cancelled"


@pytest.mark.parametrize(
    "body",
    [
        {**TINY, "ar": {"start_deg": -10, "stop_deg": 10, "step_deg": 3}},  # not whole steps
        {**TINY, "se": {"start_deg": 0, "stop_deg": 180, "step_deg": 20}},  # beyond the thesis's SE
        {**TINY, "activations": [2.0]},
        {**TINY, "activations": [0.1, 0.1]},
        {**TINY, "activations": []},
        {"ar": {"start_deg": -90, "stop_deg": 98, "step_deg": 1}},  # too many poses
        {**TINY, "model": "/etc/passwd"},  # only the built-in model: no paths from users
    ],
)
def test_bad_generation_requests_get_422_and_queue_nothing(
    api: httpx.Client, patient: dict[str, Any], body: dict[str, Any]
) -> None:
    r = api.post(f"/api/patients/{patient['id']}/maps/generate", json=body)
    assert r.status_code == 422, r.text
    assert api.get(f"/api/patients/{patient['id']}/jobs").json() == []


def test_live_job_stream_needs_a_valid_token(server: ServerProcess) -> None:
    for query in ("", "?token=garbage"):
        with pytest.raises(InvalidStatus):
            connect(server.url.replace("http://", "ws://") + f"/api/jobs/1/live{query}", open_timeout=10)


def test_only_clinicians_start_or_cancel_jobs(api: httpx.Client, server: ServerProcess, patient: dict) -> None:
    api.post("/api/users", json={"username": "jobsvc", "password": "long-enough-password", "role": "service"})
    with login(server.url, "jobsvc", "long-enough-password") as c:
        assert c.post(f"/api/patients/{patient['id']}/maps/generate", json=TINY).status_code == 403
        assert c.post("/api/jobs/1/cancel").status_code == 403
        assert c.get(f"/api/patients/{patient['id']}/jobs").status_code == 200


def test_a_job_interrupted_by_a_restart_resumes(tmp_path: Path) -> None:
    server = ServerProcess(tmp_path).start()
    try:
        with login(server.url) as c:
            job = c.post("/api/patients/1/maps/generate", json=MEDIUM).json()
            wait_for(c, job["id"], lambda j: j["progress_done"] > 0)
    finally:
        server.stop()
    with sqlite3.connect(tmp_path / "cuffguard.sqlite3") as db:  # stopped mid-job: back in the queue
        assert db.execute("SELECT status FROM jobs WHERE id = ?", (job["id"],)).fetchone() == ("queued",)
    assert not (tmp_path / "jobs" / str(job["id"]) / "maps.npz").exists()
    again = ServerProcess(tmp_path).start()
    try:
        with login(again.url) as c:
            done = wait_for(c, job["id"], finished)
            assert done["status"] == "succeeded", done
            assert c.get(f"/api/patients/1/maps/{done['result_map_id']}").json()["grid"]["pe"]["count"] == 9
    finally:
        again.stop()
