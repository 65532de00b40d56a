"""Shoulder registration through the API: a registration session (mode transparent, the stand-in's therapist
sweep), its summary's fit, and a clinician accepting it into the profile with the audit trail; every refusal
(another patient's session, a guided session, too little motion, a patient account) with its status."""

from __future__ import annotations

import json
import time
from typing import Any

import httpx
import numpy as np
from api_server import ServerProcess, login

pytest_plugins = ("conftest_api",)

RUN = {"realtime": False, "rate_hz": 200.0, "threshold": {"overall_percent": 2.4}}


def finished(api: httpx.Client, body: dict[str, Any], timeout_s: float = 120.0) -> dict[str, Any]:
    """Create, start and wait for a session to end; its record."""
    created = api.post("/api/sessions", json={**RUN, **body})
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    assert api.post(f"/api/sessions/{sid}/start").status_code == 200
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        row = api.get(f"/api/sessions/{sid}").json()
        if row["status"] in ("finished", "failed", "safe_state"):
            return dict(row)
        time.sleep(0.2)
    raise AssertionError(f"session {sid} did not end: {row}")


def test_a_registration_is_accepted_into_the_profile_with_its_audit(
    api: httpx.Client, server: ServerProcess, patient_with_maps: tuple[dict, dict]
) -> None:
    patient, _ = patient_with_maps
    pid = patient["id"]
    row = finished(api, {"patient_id": pid, "mode": "transparent", "scenario": "registration", "duration_s": 20.0})
    assert row["status"] == "finished", row
    reg = api.get(f"/api/sessions/{row['id']}/summary").json()["registration"]
    fit = reg["fit"]
    assert fit["verdict"] == "good", reg
    # on the stand-in the simulated shoulder sits where the profile says: the fit finds it
    assert np.linalg.norm(np.array(fit["centre_m"]) - patient["p_base_shoulder_m"]) <= 0.01
    body = {"session_id": row["id"], "accept_upper_arm_length": True, "reason": "first session of the block"}
    accepted = api.post(f"/api/patients/{pid}/shoulder-registration", json=body)
    assert accepted.status_code == 200, accepted.text
    a = accepted.json()
    assert a["p_base_shoulder_m"] == [round(v, 5) for v in fit["centre_m"]]
    assert a["patient"]["p_base_shoulder_m"] == a["p_base_shoulder_m"]
    assert a["upper_arm_length_m"] == round(fit["radius_m"], 4) and abs(a["upper_arm_length_m"] - 0.31) <= 0.01
    assert a["previous_p_base_shoulder_m"] == patient["p_base_shoulder_m"] and a["accepted_by"] == "clinician"
    assert api.get(f"/api/patients/{pid}").json()["p_base_shoulder_m"] == a["p_base_shoulder_m"]
    events = [json.loads(line) for line in (server.data_dir / "audit.jsonl").read_text().splitlines()]
    mine = [e for e in events if e["event"] == "shoulder registration accepted" and e["patient_id"] == pid]
    assert len(mine) == 1 and mine[0]["session_id"] == row["id"] and mine[0]["by"] == "clinician"
    assert mine[0]["previous_p_base_shoulder_m"] == patient["p_base_shoulder_m"]
    assert mine[0]["reason"] == "first session of the block"
    # a patient account may not accept it (nor any other role than clinician)
    api.post("/api/users", json={"username": "regpat", "password": "long-enough-password", "role": "patient",
                                 "patient_id": pid})  # fmt: skip
    with login(server.url, "regpat", "long-enough-password") as c:
        assert c.post(f"/api/patients/{pid}/shoulder-registration", json=body).status_code == 403
    # the session is this patient's: another patient cannot take its fit
    wrong = api.post("/api/patients/1/shoulder-registration", json={"session_id": row["id"]})
    assert wrong.status_code == 422 and "not 1's" in wrong.json()["detail"][0]["msg"], wrong.text


def test_what_is_no_good_registration_is_refused_with_why(
    api: httpx.Client, patient_with_maps: tuple[dict, dict]
) -> None:
    patient, _ = patient_with_maps
    pid = patient["id"]
    still = finished(api, {"patient_id": pid, "mode": "transparent", "scenario": "passive", "duration_s": 1.0})
    r = api.post(f"/api/patients/{pid}/shoulder-registration", json={"session_id": still["id"]})
    assert r.status_code == 409 and "too little motion" in r.json()["detail"], r.text
    guided = finished(api, {"patient_id": pid, "mode": "free", "scenario": "passive", "duration_s": 0.5})
    r = api.post(f"/api/patients/{pid}/shoulder-registration", json={"session_id": guided["id"]})
    assert r.status_code == 409 and "no registration session" in r.json()["detail"]
    assert api.post(f"/api/patients/{pid}/shoulder-registration", json={"session_id": 999999}).status_code == 404
    assert api.get(f"/api/patients/{pid}").json()["p_base_shoulder_m"] == patient["p_base_shoulder_m"]
