"""Therapy plans against a real server: create, read, list (clinic-wide and the patient's), replace, delete, each
write in the audit trail; 422s naming the field; roles; a session from a plan gets its mode, threshold and range of
motion (the phase of the week after surgery), fields given in the request win, and the session keeps the plan."""

from __future__ import annotations

import json
from datetime import UTC, datetime, timedelta
from typing import Any

import httpx
import pytest
from api_server import ServerProcess, login

from app.core.audit import read_audit

pytest_plugins = ("conftest_api",)

ROM = {"ar_deg": {"low": -30, "high": 30}, "pe_deg": {"low": 0, "high": 120}, "se_deg": {"low": 10, "high": 90}}
PHASES = [
    {"label": "protection", "from_week": 0, "to_week": 5, "threshold": {"overall_percent": 1.5},
     "range_of_motion": {**ROM, "se_deg": {"low": 10, "high": 60}}},
    {"label": "active", "from_week": 6, "to_week": 11, "threshold": {"overall_percent": 2.8},
     "range_of_motion": ROM},
]  # fmt: skip
SESSION = {"patient_id": 1, "scenario": "exp3", "realtime": False, "rate_hz": 200.0}


def plan_body(**overrides: Any) -> dict[str, Any]:
    body: dict[str, Any] = {
        "name": "Held AR at -20",
        "patient_id": None,
        "mode": "fixed_ar",
        "mode_ar_deg": -20.0,
        "stiffness": {"k_high_pos": 700.0, "k_low_pos": 300.0},
        "duration_s": 90.0,
        "threshold": {"overall_percent": 2.2},
        "range_of_motion": ROM,
    }
    return body | overrides


def made(api: httpx.Client, **overrides: Any) -> dict[str, Any]:
    r = api.post("/api/plans", json=plan_body(**overrides))
    assert r.status_code == 201, r.text
    return dict(r.json())


def audit_events(server: ServerProcess, plan_id: int) -> list[dict[str, Any]]:
    return [e for e in read_audit(server.data_dir) if e.get("plan_id") == plan_id]


def test_create_read_list_replace_delete_each_audited(
    api: httpx.Client, server: ServerProcess, patient: dict[str, Any]
) -> None:
    clinic = made(api, name="  Clinic-wide free  ", mode="free", mode_ar_deg=None)
    own = made(api, patient_id=patient["id"], phases=PHASES, threshold=None, range_of_motion=None)
    assert clinic["name"] == "Clinic-wide free" and clinic["created_by"] == "clinician"
    assert api.get(f"/api/plans/{own['id']}").json() == own
    assert [p["from_week"] for p in own["phases"]] == [0, 6]

    applying = [p["id"] for p in api.get("/api/plans", params={"patient_id": patient["id"]}).json()]
    assert clinic["id"] in applying and own["id"] in applying
    elsewhere = [p["id"] for p in api.get("/api/plans", params={"patient_id": 1}).json()]
    assert clinic["id"] in elsewhere and own["id"] not in elsewhere  # another patient's plan does not apply

    changed = api.put(f"/api/plans/{clinic['id']}", json=plan_body(name="Clinic-wide, 2 min", duration_s=120.0))
    assert changed.status_code == 200, changed.text
    assert changed.json()["duration_s"] == 120.0 and changed.json()["mode"] == "fixed_ar"
    assert api.get(f"/api/plans/{clinic['id']}").json()["name"] == "Clinic-wide, 2 min"

    assert api.delete(f"/api/plans/{clinic['id']}").status_code == 204
    assert api.get(f"/api/plans/{clinic['id']}").status_code == 404
    assert api.delete(f"/api/plans/{clinic['id']}").status_code == 404
    assert api.put(f"/api/plans/{clinic['id']}", json=plan_body()).status_code == 404

    events = audit_events(server, clinic["id"])
    assert [e["event"] for e in events] == ["plan created", "plan updated", "plan deleted"]
    assert all(e["by"] == "clinician" for e in events)
    assert events[1]["old"]["name"] == "Clinic-wide free" and events[1]["new"]["name"] == "Clinic-wide, 2 min"
    assert events[2]["old"]["duration_s"] == 120.0 and events[2]["new"] is None


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"name": "   "}, "name"),
        ({"mode_ar_deg": None}, "mode_ar_deg"),  # fixed_ar holds AR: the angle is needed
        ({"mode_ar_deg": -60.0}, "mode_ar_deg"),  # outside the plan's AR -30..30
        ({"mode": "fixed_position", "mode_pe_deg": 60.0}, "mode_se_deg"),
        ({"mode": "fixed_position", "mode_pe_deg": 60.0, "mode_se_deg": 100.0}, "mode_se_deg"),
        ({"threshold": {"overall_percent": 0.1}}, "overall_percent"),  # below the clinical range
        ({"threshold": {"overall_percent": 12}}, "overall_percent"),
        ({"stiffness": {"k_low_pos": 900.0}}, "k_low_pos"),  # above the unsafe one (800 by default)
        ({"duration_s": 0}, "duration_s"),
        ({"range_of_motion": {**ROM, "pe_deg": {"low": 90, "high": 40}}}, "pe_deg"),
        ({"range_of_motion": {**ROM, "ar_deg": {"low": -120, "high": 30}}}, "range_of_motion"),
        ({"phases": PHASES}, "phases"),  # a threshold and range both once and per phase
        ({"threshold": None, "range_of_motion": None, "phases": [PHASES[0], {**PHASES[1], "from_week": 5}]}, "phases"),
        ({"threshold": None, "range_of_motion": None, "phases": [{**PHASES[0], "to_week": -1}]}, "to_week"),
        ({"threshold": None, "range_of_motion": None, "phases": [{**PHASES[1], "from_week": 12}]}, "phases"),
        ({"mode_ar_deg": -25.0, "range_of_motion": None, "threshold": None,
          "phases": [{**PHASES[0], "range_of_motion": {**ROM, "ar_deg": {"low": -20, "high": 20}}}]}, "mode_ar_deg"),
        ({"patient_id": True}, "patient_id"),
        ({"log_path": "/tmp/x"}, "log_path"),
    ],
)  # fmt: skip
def test_invalid_plans_get_422_naming_the_field(api: httpx.Client, overrides: dict[str, Any], field: str) -> None:
    before = len(api.get("/api/plans").json())
    r = api.post("/api/plans", json=plan_body(**overrides))
    assert r.status_code == 422, r.text
    assert field in json.dumps(r.json()["detail"]), r.text
    assert len(api.get("/api/plans").json()) == before  # nothing stored


@pytest.mark.parametrize(
    ("field", "raw"), [("duration_s", "NaN"), ("mode_ar_deg", "Infinity"), ("duration_s", "1e999")]
)
def test_nan_and_infinity_are_refused(api: httpx.Client, field: str, raw: str) -> None:
    body = json.dumps(plan_body(**{field: "@"})).replace('"@"', raw)
    r = api.post("/api/plans", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][-1] == field, r.text


def test_a_plan_of_an_unknown_or_archived_patient_is_refused(api: httpx.Client, patient: dict[str, Any]) -> None:
    assert api.post("/api/plans", json=plan_body(patient_id=999999)).status_code == 404
    assert api.post(f"/api/patients/{patient['id']}/archive").status_code == 200
    r = api.post("/api/plans", json=plan_body(patient_id=patient["id"]))
    assert r.status_code == 409 and "archived" in r.text, r.text


def test_a_replacement_is_checked_as_a_new_plan(api: httpx.Client) -> None:
    plan = made(api)
    r = api.put(f"/api/plans/{plan['id']}", json=plan_body(mode_ar_deg=45.0))
    assert r.status_code == 422 and "mode_ar_deg" in r.text and "-30..30" in r.text, r.text
    assert api.get(f"/api/plans/{plan['id']}").json()["mode_ar_deg"] == -20.0  # unchanged


def test_roles(api: httpx.Client, server: ServerProcess, patient: dict[str, Any]) -> None:
    clinic = made(api)
    own = made(api, patient_id=patient["id"])
    other = made(api, patient_id=1)
    for name, role, pid in (("planpat", "patient", patient["id"]), ("plansvc", "service", None)):
        r = api.post("/api/users", json={"username": name, "password": "long-enough-password", "role": role,
                                         "patient_id": pid})  # fmt: skip
        assert r.status_code == 201, r.text
    with login(server.url, "planpat", "long-enough-password") as c:
        assert [p["id"] for p in c.get("/api/plans").json()] == [own["id"]]
        assert [p["id"] for p in c.get("/api/plans", params={"patient_id": patient["id"]}).json()] == [own["id"]]
        assert c.get("/api/plans", params={"patient_id": 1}).status_code == 403
        assert c.get(f"/api/plans/{own['id']}").status_code == 200
        assert c.get(f"/api/plans/{other['id']}").status_code == 403
        assert c.get(f"/api/plans/{clinic['id']}").status_code == 403  # only plans of its own patient id
        assert c.post("/api/plans", json=plan_body(patient_id=patient["id"])).status_code == 403
        assert c.put(f"/api/plans/{own['id']}", json=plan_body(patient_id=patient["id"])).status_code == 403
        assert c.delete(f"/api/plans/{own['id']}").status_code == 403
    with login(server.url, "plansvc", "long-enough-password") as c:
        assert c.get(f"/api/plans/{other['id']}").status_code == 200
        assert c.post("/api/plans", json=plan_body()).status_code == 403
        assert c.put(f"/api/plans/{clinic['id']}", json=plan_body()).status_code == 403
        assert c.delete(f"/api/plans/{clinic['id']}").status_code == 403
    for method, path in (("GET", "/api/plans"), ("POST", "/api/plans"), ("GET", f"/api/plans/{clinic['id']}"),
                         ("DELETE", f"/api/plans/{clinic['id']}")):  # fmt: skip
        assert httpx.request(method, server.url + path).status_code == 401
    assert api.get(f"/api/plans/{own['id']}").status_code == 200  # nothing deleted


def session_from(api: httpx.Client, **body: Any) -> dict[str, Any]:
    r = api.post("/api/sessions", json=SESSION | body)
    assert r.status_code == 201, r.text
    return dict(r.json())


def view_rom(api: httpx.Client, sid: int) -> dict[str, list[float]]:
    """The range of motion in the control process's config (what the patient view draws)."""
    r = api.get(f"/api/sessions/{sid}/view")
    assert r.status_code == 200, r.text
    return dict(r.json()["range_of_motion"])


def test_a_session_from_a_plan_takes_its_mode_threshold_range_and_stiffness(api: httpx.Client) -> None:
    plan = made(api)
    s = session_from(api, plan_id=plan["id"])
    assert (s["mode"], s["mode_ar_deg"], s["duration_s"]) == ("fixed_ar", -20.0, 90.0)
    assert s["threshold"]["overall_percent"] == 2.2
    assert s["stiffness"]["k_high_pos"] == 700.0 and s["stiffness"]["k_low_pos"] == 300.0
    assert s["plan"]["plan_id"] == plan["id"] and s["plan"]["name"] == plan["name"]
    assert s["plan_id"] == plan["id"]
    assert view_rom(api, s["id"]) == {"ar_deg": [-30, 30], "pe_deg": [0, 120], "se_deg": [10, 90]}
    # the session keeps the plan's id and name when the plan is deleted
    assert api.delete(f"/api/plans/{plan['id']}").status_code == 204
    kept = api.get(f"/api/sessions/{s['id']}").json()
    assert kept["plan"]["name"] == plan["name"] and kept["threshold"]["overall_percent"] == 2.2
    assert api.post("/api/sessions", json=SESSION | {"plan_id": plan["id"]}).status_code == 404


def test_fields_given_in_the_request_win_over_the_plan(api: httpx.Client) -> None:
    plan = made(api)
    s = session_from(api, plan_id=plan["id"], threshold={"overall_percent": 3.0}, duration_s=20.0,
                     stiffness={"k_high_pos": 900.0}, mode_ar_deg=10.0)  # fmt: skip
    assert s["threshold"]["overall_percent"] == 3.0 and s["duration_s"] == 20.0
    assert s["stiffness"] == {"k_high_pos": 900.0, "k_low_pos": 300.0, "k_high_rot": None, "k_low_rot": None}
    assert (s["mode"], s["mode_ar_deg"]) == ("fixed_ar", 10.0)  # the plan's mode, the request's angle
    free = session_from(api, plan_id=plan["id"], mode="free")
    assert free["mode"] == "free" and free["mode_ar_deg"] is None  # the plan's held angle belongs to its mode
    # the range of motion is the plan's: a held angle given outside it is refused, naming the field
    r = api.post("/api/sessions", json=SESSION | {"plan_id": plan["id"], "mode_ar_deg": -50.0})
    assert r.status_code == 422 and "mode_ar_deg" in r.text and "-30..30" in r.text, r.text
    # a request stiffness that breaks k_low <= k_high with the plan's values
    r = api.post("/api/sessions", json=SESSION | {"plan_id": plan["id"], "stiffness": {"k_high_pos": 200.0}})
    assert r.status_code == 422 and "k_low_pos" in r.text, r.text


def test_the_phase_follows_the_week_after_surgery(api: httpx.Client) -> None:
    plan = made(api, mode="free", mode_ar_deg=None, threshold=None, range_of_motion=None, phases=PHASES)
    first = session_from(api, plan_id=plan["id"])  # the demo profile has no surgery date: the first phase
    assert first["threshold"]["overall_percent"] == 1.5
    assert first["plan"]["week_source"] == "first_phase" and "no surgery date" in first["plan"]["note"]
    assert view_rom(api, first["id"])["se_deg"] == [10, 60]
    later = session_from(api, plan_id=plan["id"], week_after_surgery=8)
    assert later["threshold"]["overall_percent"] == 2.8 and later["plan"]["phase"]["label"] == "active"
    assert later["plan"]["week"] == 8 and later["plan"]["week_source"] == "request"
    assert view_rom(api, later["id"])["se_deg"] == [10, 90]
    r = api.post("/api/sessions", json=SESSION | {"plan_id": plan["id"], "week_after_surgery": 20})
    assert r.status_code == 422 and "week_after_surgery" in r.text and "weeks 6..11" in r.text, r.text
    r = api.post("/api/sessions", json=SESSION | {"plan_id": plan["id"], "week_after_surgery": -1})
    assert r.status_code == 422 and "week_after_surgery" in r.text


def test_the_range_is_never_wider_than_the_patients(api: httpx.Client, patient_with_maps: tuple[dict, dict]) -> None:
    patient, _ = patient_with_maps
    narrow = {"ar_deg": {"low": -10, "high": 50}, "pe_deg": {"low": 10, "high": 100}, "se_deg": {"low": 0, "high": 70}}
    assert api.patch(f"/api/patients/{patient['id']}", json={"range_of_motion": narrow}).status_code == 200
    plan = made(api, mode="free", mode_ar_deg=None)
    s = session_from(api, plan_id=plan["id"], patient_id=patient["id"])
    assert view_rom(api, s["id"]) == {"ar_deg": [-10, 30], "pe_deg": [10, 100], "se_deg": [10, 70]}
    assert s["range_of_motion"]["ar_deg"] == {"low": -10, "high": 30}
    apart = made(api, mode="free", mode_ar_deg=None,
                 range_of_motion={**ROM, "ar_deg": {"low": -60, "high": -20}})  # fmt: skip
    r = api.post("/api/sessions", json=SESSION | {"plan_id": apart["id"], "patient_id": patient["id"]})
    assert r.status_code == 422 and "plan_id" in r.text and "do not overlap" in r.text, r.text


def test_a_plan_of_another_patient_is_refused(api: httpx.Client, patient: dict[str, Any]) -> None:
    theirs = made(api, patient_id=patient["id"])
    r = api.post("/api/sessions", json=SESSION | {"plan_id": theirs["id"]})  # for patient 1
    assert r.status_code == 422 and "plan_id" in r.text and f"patient {patient['id']}'s" in r.text, r.text


def test_the_session_report_names_the_plan(api: httpx.Client) -> None:
    plan = made(api, name="Report <b>plan</b>", mode="free", mode_ar_deg=None, threshold=None, range_of_motion=None,
                phases=PHASES)  # fmt: skip
    s = session_from(api, plan_id=plan["id"], week_after_surgery=7)
    report = api.get(f"/api/sessions/{s['id']}/report")
    assert report.status_code == 200, report.text
    assert "Therapy plan" in report.text and "Report &lt;b&gt;plan&lt;/b&gt;" in report.text
    assert "weeks 6..11 after surgery (active)" in report.text
    plain = api.get(f"/api/sessions/{session_from(api)['id']}/report")
    assert plain.status_code == 200 and "Therapy plan" not in plain.text


def test_plan_changes_are_in_the_clinics_audit_trail(api: httpx.Client) -> None:
    plan = made(api, name="Audited")
    api.put(f"/api/plans/{plan['id']}", json=plan_body(name="Audited", duration_s=45.0))
    api.delete(f"/api/plans/{plan['id']}")
    trail = api.get("/api/audit", params={"action": "plan", "limit": 5000})
    assert trail.status_code == 200, trail.text
    mine = [e for e in trail.json() if e["target"] == {"type": "plan", "id": plan["id"]}]
    assert [e["action"] for e in reversed(mine)] == ["plan.create", "plan.update", "plan.delete"], mine
    assert all(e["who"] == "clinician" for e in mine)
    update = next(e for e in mine if e["action"] == "plan.update")
    assert update["old"] == {"duration_s": 90.0} and update["new"] == {"duration_s": 45.0}


def test_the_profiles_surgery_date_picks_the_phase(api: httpx.Client, patient_with_maps: tuple[dict, dict]) -> None:
    patient, _ = patient_with_maps
    surgery = (datetime.now(UTC).date() - timedelta(weeks=8, days=2)).isoformat()
    assert api.patch(f"/api/patients/{patient['id']}", json={"surgery_date": surgery}).status_code == 200
    plan = made(api, mode="free", mode_ar_deg=None, threshold=None, range_of_motion=None, phases=PHASES)
    s = session_from(api, plan_id=plan["id"], patient_id=patient["id"])
    assert s["plan"]["week"] == 8 and s["plan"]["week_source"] == "surgery_date", s["plan"]
    assert s["threshold"]["overall_percent"] == 2.8 and f"surgery on {surgery}" in s["plan"]["note"]
    told = session_from(api, plan_id=plan["id"], patient_id=patient["id"], week_after_surgery=3)  # the request wins
    assert told["plan"]["week_source"] == "request" and told["threshold"]["overall_percent"] == 1.5
