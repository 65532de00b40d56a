"""A patient's progress across sessions (GET /api/patients/{id}/progress, .csv, .png) from real sessions."""

from __future__ import annotations

import csv
import io
from typing import Any

import httpx
from api_server import ServerProcess, login
from test_api_sessions import wait_status

pytest_plugins = ("conftest_api",)
ENDED = ("finished", "failed", "safe_state")


def run_session(api: httpx.Client, patient_id: int, **overrides: Any) -> int:
    body = {"patient_id": patient_id, "scenario": "exp3", "realtime": False, "duration_s": 3.0, "rate_hz": 200.0}
    sid = api.post("/api/sessions", json=body | overrides).json()["id"]
    assert api.post(f"/api/sessions/{sid}/start").status_code == 200
    wait_status(api, sid, ENDED, timeout_s=90)
    return int(sid)


def test_progress_has_one_entry_per_ended_session_with_its_figures(
    server: ServerProcess, api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    patient, _ = patient_with_maps
    pid = int(patient["id"])
    assert api.put(f"/api/patients/{pid}/threshold", json={"overall_percent": 2.4}).status_code == 200
    assert api.get(f"/api/patients/{pid}/progress").json() == []
    first = run_session(api, pid)
    second = run_session(api, pid, threshold={"overall_percent": 3.0})
    never = api.post("/api/sessions", json={"patient_id": pid, "realtime": False}).json()["id"]  # not started
    entries = api.get(f"/api/patients/{pid}/progress").json()
    assert [e["session_id"] for e in entries] == [first, second] and never not in [e["session_id"] for e in entries]
    e = entries[0]
    assert e["status"] == "finished" and 2.5 < e["duration_s"] < 3.5 and e["threshold_percent"] == 2.4
    assert entries[1]["threshold_percent"] == 3.0
    assert set(e["range_covered_deg"]) == {"AR", "PE", "SE"}
    assert all(lo <= hi for lo, hi in e["range_covered_deg"].values())
    tendons = {"supraspinatus", "infraspinatus", "subscapularis", "teres_minor"}
    assert set(e["peak_strain_by_tendon_percent"]) == tendons
    assert max(e["peak_strain_by_tendon_percent"].values()) == e["peak_strain_percent"]
    assert e["time_guided_by_zones_s"] is not None and e["time_at_range_limits_s"] is not None
    assert e["time_guided_by_zones_s"] + e["time_at_range_limits_s"] <= e["time_guided_s"] + 1e-9

    response = api.get(f"/api/patients/{pid}/progress.csv")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert [int(r["session_id"]) for r in rows] == [first, second] and rows[0]["status"] == "finished"
    png = api.get(f"/api/patients/{pid}/progress.png")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG") and len(png.content) > 20_000


def test_progress_is_the_patients_own(server: ServerProcess, api: httpx.Client, patient: dict[str, Any]) -> None:
    assert api.get("/api/patients/999999/progress").status_code == 404
    made = api.post("/api/users", json={"username": "progress-patient", "password": "a-long-patient-passphrase-7",
                                        "role": "patient", "patient_id": 1})  # fmt: skip
    assert made.status_code in (201, 409), made.text
    with login(server.url, "progress-patient", "a-long-patient-passphrase-7") as own:
        assert own.get("/api/patients/1/progress").status_code == 200
        for suffix in ("progress", "progress.csv", "progress.png"):
            assert own.get(f"/api/patients/{patient['id']}/{suffix}").status_code == 403
