"""The audit trail against a real server: every change that matters leaves an entry (who, when, action, target,
old and new), in the transaction of the change; GET /api/audit's filters and CSV export; only clinicians with
the admin right read it; concurrent threshold changes keep the old -> new chain in the trail too."""

from __future__ import annotations

import csv
import io
import json
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime, timedelta
from typing import Any

import httpx
from api_server import DEMO_MAPS, ServerProcess, login, patient_body
from test_api_sessions import DEMO, wait_status

pytest_plugins = ("conftest_api",)


def trail(api: httpx.Client, **params: Any) -> list[dict[str, Any]]:
    """The entries, oldest first."""
    response = api.get("/api/audit", params={"limit": 5000, **params})
    assert response.status_code == 200, response.text
    return list(reversed(response.json()))


def one(entries: list[dict[str, Any]], action: str) -> dict[str, Any]:
    found = [e for e in entries if e["action"] == action]
    assert len(found) == 1, (action, [e["action"] for e in entries])
    return found[0]


def recent(entry: dict[str, Any], since: datetime) -> bool:
    return since - timedelta(seconds=1) <= datetime.fromisoformat(entry["when"]) <= datetime.now(UTC)


def test_profile_threshold_and_maps_changes_are_in_the_trail(api: httpx.Client) -> None:
    since = datetime.now(UTC)
    made = api.post("/api/patients", json=patient_body(name="Audit Patient")).json()
    pid = made["id"]
    rom = {**made["range_of_motion"], "ar_deg": {"low": -50.0, "high": 50.0}}
    assert api.patch(f"/api/patients/{pid}", json={"notes": "after week 2", "range_of_motion": rom}).status_code == 200
    for value, why in ((2.0, "start low"), (2.6, "week 3")):
        body = {"overall_percent": value, "reason": why}
        assert api.put(f"/api/patients/{pid}/threshold", json=body).status_code == 200
    with open(DEMO_MAPS, "rb") as f:
        maps = api.post(f"/api/patients/{pid}/maps", files={"file": ("demo.npz", f)}).json()
    assert api.delete(f"/api/patients/{pid}/maps/{maps['id']}").status_code == 204
    assert api.post(f"/api/patients/{pid}/archive").status_code == 200
    assert api.patch(f"/api/patients/{pid}", json={"notes": "refused"}).status_code == 409  # archived: no change
    assert api.post(f"/api/patients/{pid}/restore").status_code == 200

    entries = trail(api, patient_id=pid)
    assert [e["action"] for e in entries] == [
        "patient.create", "patient.update", "threshold.set", "threshold.set", "maps.import", "maps.delete",
        "patient.archive", "patient.restore",
    ]  # fmt: skip
    assert all(e["who"] == "clinician" and e["who_id"] == 1 and recent(e, since) for e in entries)
    assert all(e["patient_id"] == pid for e in entries)
    assert one(entries, "patient.create")["new"]["name"] == "Audit Patient"
    update = one(entries, "patient.update")
    assert update["target"] == {"type": "patient", "id": pid}
    assert update["old"] == {"notes": "created by the tests", "range_of_motion": made["range_of_motion"]}
    assert update["new"] == {"notes": "after week 2", "range_of_motion": rom}
    first, second = (e for e in entries if e["action"] == "threshold.set")
    assert first["old"] is None and first["new"]["overall_percent"] == 2.0 and first["detail"]["reason"] == "start low"
    assert second["old"] == first["new"] and second["new"]["overall_percent"] == 2.6
    imported, deleted = one(entries, "maps.import"), one(entries, "maps.delete")
    assert imported["target"] == deleted["target"] == {"type": "maps", "id": maps["id"]}
    assert imported["new"]["sha256"] == maps["sha256"] == deleted["old"]["sha256"] and deleted["new"] is None
    assert one(entries, "patient.archive")["new"] == {"archived": True}


def test_session_commands_are_in_the_trail(api: httpx.Client, server: ServerProcess) -> None:
    stiffness = {"k_high_pos": 900.0, "k_low_rot": 10.0}
    body = {**DEMO, "realtime": False, "duration_s": 600.0, "stiffness": stiffness,
            "mode": "fixed_ar", "mode_ar_deg": 20.0}  # fmt: skip
    created = api.post("/api/sessions", json=body).json()
    sid = created["id"]
    assert api.post(f"/api/sessions/{sid}/start").status_code == 200
    assert api.post(f"/api/sessions/{sid}/pause").status_code == 200  # the safety lane
    assert api.post(f"/api/sessions/{sid}/resume").status_code == 200
    assert api.put(f"/api/sessions/{sid}/threshold", json={"overall_percent": 3.0}).status_code == 200
    assert api.post(f"/api/sessions/{sid}/stop").status_code == 200  # the safety lane
    wait_status(api, sid, ("finished", "failed", "safe_state"), timeout_s=120)
    entries = [e for e in trail(api, action="session") if e["target"] == {"type": "session", "id": sid}]
    assert [e["action"] for e in entries] == [
        "session.create", "session.start", "session.pause", "session.resume", "session.threshold", "session.stop",
        "session.end",
    ]  # fmt: skip
    assert all(e["who"] == "clinician" for e in entries[:-1]) and entries[-1]["who"] == "server"
    # the safety parameters it was created with, the unset stiffnesses at their defaults (400 N/m, 30 Nm/rad)
    assert one(entries, "session.create")["new"] == {
        "mode": "fixed_ar", "mode_ar_deg": 20.0, "mode_pe_deg": None, "mode_se_deg": None,
        "threshold": created["threshold"], "range_of_motion": created["range_of_motion"], "duration_s": 600.0,
        "backend": "mujoco", "robot": "mujoco-sim", "map_id": created["map_id"],
        "k_high_pos": 900.0, "k_low_pos": 400.0, "k_high_rot": 30.0, "k_low_rot": 10.0,
    }  # fmt: skip
    assert one(entries, "session.pause")["old"] == {"status": "running"}
    assert one(entries, "session.pause")["new"] == {"status": "paused"}
    changed = one(entries, "session.threshold")
    assert changed["old"]["overall_percent"] == 2.4 and changed["new"]["overall_percent"] == 3.0
    assert one(entries, "session.end")["detail"] == {"reason": "operator stop"}


def test_logins_and_account_changes_are_in_the_trail(api: httpx.Client, server: ServerProcess) -> None:
    since = datetime.now(UTC)
    body = {"username": "audit-svc", "password": "a long service pass phrase", "role": "service"}
    uid = api.post("/api/users", json=body).json()["id"]
    bad = httpx.post(f"{server.url}/api/auth/token", data={"username": "audit-svc", "password": "wrong guess"})
    assert bad.status_code == 401
    login(server.url, "audit-svc", body["password"]).close()
    assert api.patch(f"/api/users/{uid}", json={"active": False}).status_code == 200

    entries = [e for e in trail(api, since=since.isoformat()) if e["target"]["id"] in (uid, None)]
    assert [e["action"] for e in entries] == ["user.create", "login.failed", "login", "user.deactivate"]
    created = one(entries, "user.create")
    assert created["who"] == "clinician" and created["new"]["username"] == "audit-svc"
    assert body["password"] not in json.dumps(entries) and "argon2" not in json.dumps(entries)
    failed = one(entries, "login.failed")
    assert failed["who"] == "audit-svc" and failed["detail"]["address"] == "127.0.0.1"
    assert one(entries, "login")["who"] == "audit-svc" and one(entries, "login")["who_id"] == uid
    off = one(entries, "user.deactivate")
    assert off["old"] == {"active": True} and off["new"] == {"active": False} and off["who"] == "clinician"
    assert trail(api, user="audit-svc", since=since.isoformat()) == [
        e for e in entries if e["who"] == "audit-svc"
    ]  # the filter by account


def test_filters_and_csv(api: httpx.Client, patient: dict[str, Any]) -> None:
    pid = patient["id"]
    api.put(f"/api/patients/{pid}/threshold", json={"overall_percent": 2.2, "reason": 'csv, with "quotes"'})
    mine = trail(api, patient_id=pid)
    assert {e["patient_id"] for e in mine} == {pid} and len(mine) == 2  # created, threshold
    assert [e["action"] for e in trail(api, patient_id=pid, action="threshold")] == ["threshold.set"]
    future = (datetime.now(UTC) + timedelta(hours=1)).isoformat()
    assert trail(api, patient_id=pid, since=future) == []
    assert trail(api, patient_id=pid, until=mine[1]["when"]) == mine[:1]  # until: before it
    assert len(api.get("/api/audit", params={"limit": 1}).json()) == 1
    for bad in ({"since": "2026-01-01T00:00:00"}, {"limit": 0}, {"format": "xml"}, {"patient_id": "x"}):
        r = api.get("/api/audit", params=bad)
        assert r.status_code == 422, (bad, r.text)
        assert next(iter(bad)) in r.text

    response = api.get("/api/audit", params={"patient_id": pid, "format": "csv"})
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    assert "attachment" in response.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert [r["action"] for r in rows] == ["threshold.set", "patient.create"]  # newest first
    assert datetime.fromisoformat(rows[0]["when_utc"]) == datetime.fromisoformat(mine[1]["when"])
    assert rows[0]["who"] == "clinician" and rows[0]["when_clinic"] == rows[0]["when_utc"]  # the zone: UTC here
    assert json.loads(rows[0]["detail"]) == {"reason": 'csv, with "quotes"'}
    assert json.loads(rows[0]["new"])["overall_percent"] == 2.2 and rows[0]["old"] == ""


def test_only_admins_read_the_trail(api: httpx.Client, server: ServerProcess) -> None:
    for name, role in (("audit-clin", "clinician"), ("audit-serv", "service")):
        api.post("/api/users", json={"username": name, "password": "a long enough pass phrase", "role": role})
        with login(server.url, name, "a long enough pass phrase") as c:
            r = c.get("/api/audit")
            assert r.status_code == 403 and "admin right" in r.text
            assert c.get("/api/audit", params={"format": "csv"}).status_code == 403
            assert c.post("/api/users", json={"username": f"{name}-x", "password": "a long enough pass phrase",
                                              "role": "service"}).status_code == 403  # fmt: skip
    assert httpx.get(f"{server.url}/api/audit").status_code == 401


def test_concurrent_threshold_changes_keep_the_chain_in_the_trail(
    server: ServerProcess, api: httpx.Client, patient: dict[str, Any]
) -> None:
    pid = patient["id"]
    token = api.headers["Authorization"]
    values = [round(1.0 + 0.1 * k, 1) for k in range(30)]

    def put(value: float) -> int:
        with httpx.Client(base_url=server.url, headers={"Authorization": token}, timeout=60) as client:
            return client.put(f"/api/patients/{pid}/threshold", json={"overall_percent": value}).status_code

    with ThreadPoolExecutor(max_workers=12) as pool:
        assert list(pool.map(put, values)) == [200] * len(values)
    changes = trail(api, patient_id=pid, action="threshold.set")
    assert len(changes) == len(values)
    broken = [i for i in range(1, len(changes)) if changes[i]["old"] != changes[i - 1]["new"]]
    assert broken == [], f"{len(broken)} of {len(changes) - 1} entries break the chain"
    history = api.get(f"/api/patients/{pid}/threshold/history").json()
    assert [e["new"] for e in changes] == [h["new"] for h in history]  # the trail and the history agree


def test_therapy_plan_changes_are_in_the_trail(api: httpx.Client, patient: dict[str, Any]) -> None:
    from test_api_plans import plan_body

    body = plan_body(name="Audit plan", patient_id=patient["id"])
    plan = api.post("/api/plans", json=body).json()
    assert api.put(f"/api/plans/{plan['id']}", json={**body, "duration_s": 120.0}).status_code == 200
    assert api.delete(f"/api/plans/{plan['id']}").status_code == 204
    entries = [e for e in trail(api, action="plan") if e["target"] == {"type": "plan", "id": plan["id"]}]
    assert [e["action"] for e in entries] == ["plan.create", "plan.update", "plan.delete"]
    assert all(e["who"] == "clinician" and e["patient_id"] == patient["id"] for e in entries)
    assert entries[0]["new"]["name"] == "Audit plan" and entries[0]["old"] is None
    assert entries[1]["old"] == {"duration_s": 90.0} and entries[1]["new"] == {"duration_s": 120.0}
    assert entries[2]["old"]["name"] == "Audit plan" and entries[2]["new"] is None
