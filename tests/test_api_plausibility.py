"""Valid JSON that is not sense, refused with a 422 that names the field and says why (issue 12, section 3):
thresholds outside the clinical range, a safe stiffness above the unsafe one, booleans as ids, strain maps with
absurd values, a patient placement the robot cannot reach, a held angle outside the range of motion."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from api_server import DEMO_MAPS, patient_body
from pydantic import ValidationError

from controller.control.config import PatientPlacement, SessionConfig
from controller.strain_limits import MAP_STRAIN_PERCENT, THRESHOLD_PERCENT

pytest_plugins = ("conftest_api",)

LOW, HIGH = THRESHOLD_PERCENT


def _detail(response: httpx.Response) -> tuple[list[Any], str]:
    assert response.status_code == 422, response.text
    first = response.json()["detail"][0]
    return first["loc"], first["msg"]


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"overall_percent": 1e-300}, "overall_percent"),
        ({"overall_percent": 100}, "overall_percent"),
        ({"overall_percent": 0.024}, "overall_percent"),  # 2.4 % as a fraction
        ({"overall_percent": HIGH + 0.5}, "overall_percent"),
        ({"overall_percent": True}, "overall_percent"),
        ({"overall_percent": 2.4, "per_tendon_percent": {"supraspinatus": 50.0}}, "supraspinatus"),
        ({"overall_percent": 2.4, "per_tendon_percent": {"infraspinatus": 0.1}}, "infraspinatus"),
        ({"overall_percent": 2.4, "per_tendon_percent": {"teres_minor": False}}, "teres_minor"),
    ],
)
def test_thresholds_outside_the_clinical_range_are_refused(
    api: httpx.Client, patient: dict[str, Any], body: dict[str, Any], field: str
) -> None:
    url = f"/api/patients/{patient['id']}/threshold"
    loc, _msg = _detail(api.put(url, json=body))
    assert loc[-1] == field
    assert api.get(url).status_code == 404  # nothing was set
    created = api.post("/api/patients", json=patient_body(threshold=body))
    assert _detail(created)[0][-1] == field


def test_the_clinical_range_is_accepted_to_its_ends_and_documented(api: httpx.Client, patient: dict[str, Any]) -> None:
    url = f"/api/patients/{patient['id']}/threshold"
    for value in (LOW, HIGH, 2.4):
        body = {"overall_percent": value, "per_tendon_percent": {"supraspinatus": LOW, "infraspinatus": HIGH}}
        assert api.put(url, json=body).status_code == 200, value
    schema = api.get("/openapi.json").json()["components"]["schemas"]["ThresholdBase"]["properties"]
    assert (schema["overall_percent"]["minimum"], schema["overall_percent"]["maximum"]) == (LOW, HIGH)
    assert "clinical range" in schema["overall_percent"]["description"]
    per = schema["per_tendon_percent"]["additionalProperties"]
    assert (per["minimum"], per["maximum"]) == (LOW, HIGH)
    options = api.get("/api/options").json()
    assert options["threshold_percent"] == {"low": LOW, "high": HIGH}


def test_a_zone_preview_outside_the_clinical_range_is_refused(
    api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    patient, _maps = patient_with_maps
    url = f"/api/patients/{patient['id']}/zones"
    for value in (1e-300, 0.1, 100):
        assert _detail(api.get(url, params={"threshold": value}))[0] == ["query", "threshold"], value
    assert api.get(url, params={"threshold": LOW}).status_code == 200


def _session(patient: dict[str, Any], **fields: Any) -> dict[str, Any]:
    return {"patient_id": patient["id"], "threshold": {"overall_percent": 2.4}, "duration_s": 5.0, **fields}


@pytest.mark.parametrize(
    ("stiffness", "message"),
    [
        ({"k_low_pos": 900.0, "k_high_pos": 500.0}, "k_low_pos (900 N/m, when safe) must not exceed k_high_pos (500"),
        ({"k_low_pos": 900.0}, "k_low_pos (900 N/m, when safe) must not exceed k_high_pos (800"),  # the default
        ({"k_high_rot": 10.0}, "k_low_rot (15 Nm/rad, when safe) must not exceed k_high_rot (10"),
        ({"k_low_rot": 40.0, "k_high_rot": 35.0}, "k_low_rot (40 Nm/rad"),
    ],
)
def test_a_safe_stiffness_above_the_unsafe_one_is_refused(
    api: httpx.Client,
    patient_with_maps: tuple[dict[str, Any], dict[str, Any]],
    stiffness: dict[str, float],
    message: str,
) -> None:
    patient, _maps = patient_with_maps
    loc, msg = _detail(api.post("/api/sessions", json=_session(patient, stiffness=stiffness)))
    assert loc[:2] == ["body", "stiffness"] and message in msg
    assert api.get("/api/sessions", params={"patient_id": patient["id"]}).json() == []


def test_the_control_process_refuses_a_safe_stiffness_above_the_unsafe_one(tmp_path: Path) -> None:
    patient = PatientPlacement(
        R_base_shoulder=((1, 0, 0), (0, 1, 0), (0, 0, 1)), p_base_shoulder_m=(0, 0.9, 0.8), upper_arm_length_m=0.3,
        body_mass_kg=70,
    )  # fmt: skip
    base = {"patient": patient, "maps_path": DEMO_MAPS, "log_path": tmp_path / "s.mcap"}
    SessionConfig(**base, k_low_pos=800.0, k_high_pos=800.0)  # equal: allowed
    for fields in ({"k_low_pos": 801.0}, {"k_low_rot": 31.0}, {"k_high_rot": 14.0}):
        with pytest.raises(ValidationError, match="must not exceed the unsafe one"):
            SessionConfig(**base, **fields)


def test_booleans_and_floats_are_not_ids(
    api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    patient, maps = patient_with_maps
    for field, value in (("patient_id", True), ("map_id", True), ("map_id", float(maps["id"])), ("seed", True)):
        body = _session(patient, **{field: value}) if field != "patient_id" else {**_session(patient), field: value}
        assert _detail(api.post("/api/sessions", json=body))[0] == ["body", field], (field, value)
    user = {"username": "boolpatient", "password": "a-long-enough-password", "role": "patient", "patient_id": True}
    assert _detail(api.post("/api/users", json=user))[0] == ["body", "patient_id"]
    for path in ("/api/patients/true", "/api/patients/1.0", "/api/sessions/true", "/api/patients/1/maps/true"):
        assert api.get(path).status_code == 422, path
    assert api.get("/api/sessions", params={"patient_id": patient["id"]}).json() == []


def _maps_file_with(value: float) -> bytes:
    with np.load(DEMO_MAPS, allow_pickle=False) as npz:
        arrays = {name: npz[name] for name in npz.files}
    strain = arrays["strain"].copy()
    strain[0, 3, 4, 5, 1] = value
    arrays["strain"] = strain
    out = io.BytesIO()
    np.savez_compressed(out, **arrays)  # type: ignore[arg-type]
    return out.getvalue()


@pytest.mark.parametrize("value", [-1e308, 1e308, MAP_STRAIN_PERCENT[1] + 1.0, MAP_STRAIN_PERCENT[0] - 1.0])
def test_a_strain_map_with_absurd_values_is_refused_at_upload(
    api: httpx.Client, patient: dict[str, Any], value: float
) -> None:
    url = f"/api/patients/{patient['id']}/maps"
    response = api.post(url, files={"file": ("absurd.npz", _maps_file_with(value))})
    _loc, msg = _detail(response)
    assert "outside the physical range [-100, 100] %" in msg and "tendon=infraspinatus" in msg, msg
    assert api.get(url).json() == []  # nothing stored


def test_a_placement_the_robot_cannot_reach_is_refused_at_session_creation(
    api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    patient, _maps = patient_with_maps
    # within the profile's 2 m but out of an iiwa 7's 0.8 m reach; and 10 cm nearer the base than the demo
    # patient, where exp3's start pose (AR -62, PE 94.5, SE 56) misses by 3 cm (the tests' patient used to be there)
    for placement in ([1.9, 0.0, 0.3], [0.0, 0.8, 0.7]):
        assert api.patch(f"/api/patients/{patient['id']}", json={"p_base_shoulder_m": placement}).status_code == 200
        loc, msg = _detail(api.post("/api/sessions", json=_session(patient)))
        assert loc == ["body", "patient_id"]
        assert "cannot reach the scenario 'exp3''s start pose" in msg and "out of the robot's reach" in msg, msg
        assert "check the patient's shoulder position and arm length" in msg
        assert api.get("/api/sessions", params={"patient_id": patient["id"]}).json() == []
    assert api.post("/api/sessions", json=_session(patient, scenario="flexion")).status_code == 201  # reachable there
    near = {"p_base_shoulder_m": [0.0, 0.9, 0.8]}
    assert api.patch(f"/api/patients/{patient['id']}", json=near).status_code == 200
    assert api.post("/api/sessions", json=_session(patient)).status_code == 201


def test_a_held_angle_outside_the_range_of_motion_is_refused(
    api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    patient, _maps = patient_with_maps
    rom = {"ar_deg": {"low": -60.0, "high": 60.0}, "se_deg": {"low": 10.0, "high": 100.0}}
    assert api.patch(f"/api/patients/{patient['id']}", json={"range_of_motion": rom}).status_code == 200
    loc, msg = _detail(api.post("/api/sessions", json=_session(patient, mode="fixed_ar", mode_ar_deg=-90.0)))
    assert loc == ["body", "mode_ar_deg"] and "held AR -90° is outside the patient's range of motion (-60..60" in msg
    body = _session(patient, mode="fixed_position", mode_pe_deg=60.0, mode_se_deg=120.0)
    loc, msg = _detail(api.post("/api/sessions", json=body))
    assert loc == ["body", "mode_se_deg"] and "(10..100°)" in msg
    assert api.get("/api/sessions", params={"patient_id": patient["id"]}).json() == []
    ok = api.post("/api/sessions", json=_session(patient, mode="fixed_ar", mode_ar_deg=-60.0))
    assert ok.status_code == 201, ok.text
    assert json.loads(ok.text)["mode_ar_deg"] == -60.0


def test_nonsense_in_the_newer_routes_is_a_422_not_a_500(api: httpx.Client) -> None:
    """The JSON guard and the id rules hold on routes added since they were written (issue 12, 3.1)."""
    json_header = {"content-type": "application/json"}
    cases = [
        ("PUT", "/api/users/me/password", b'{"current_password": NaN, "new_password": "x"}'),
        ("PUT", "/api/users/me/password", b'{"current_password": "\\ud800", "new_password": "\\ud800"}'),
        ("PUT", "/api/sessions/1/threshold", b'{"overall_percent": Infinity}'),
        ("POST", "/api/sessions", b'{"patient_id": 1, "stiffness": {"k_low_pos": NaN}}'),
        ("POST", "/api/auth/token", b'{"username": "clinician", "password": 1e999}'),
    ]
    for method, path, body in cases:
        r = api.request(method, path, content=body, headers=json_header)
        assert r.status_code == 422, (path, r.text)
    for path in ("/api/patients/%ED%A0%80", "/api/sessions?patient_id=%ED%A0%80", "/api/patients/1/maps/%FF"):
        assert api.get(path).status_code == 422, path
    assert api.get("/api/patients/1/zones", params={"threshold": "nan", "activation": "inf"}).status_code == 422


STIFFNESS_CASES = [("k_high_pos", "100..3000 N/m"), ("k_low_pos", "100..3000 N/m"),
                   ("k_high_rot", "5..150 Nm/rad"), ("k_low_rot", "5..150 Nm/rad")]  # fmt: skip


@pytest.mark.parametrize(("field", "plausible"), STIFFNESS_CASES)
def test_a_stiffness_below_its_plausible_floor_is_refused_for_sessions_and_plans(
    api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]], field: str, plausible: str
) -> None:
    """0.001 guided the arm with 0.01 Nm while the patient view said 'guiding': refused, naming field and range."""
    patient, _maps = patient_with_maps
    stiffness = {field: 0.001} | ({"k_low_" + field[7:]: 0.001} if field.startswith("k_high") else {})
    loc, msg = _detail(api.post("/api/sessions", json=_session(patient, stiffness=stiffness)))
    assert loc[:2] == ["body", "stiffness"] and loc[2] in stiffness, loc
    assert f"{loc[2]} 0.001" in msg and f"outside the plausible range {plausible}" in msg, msg
    assert api.get("/api/sessions", params={"patient_id": patient["id"]}).json() == []
    plan = {"name": f"soft {field}", "patient_id": patient["id"], "duration_s": 30.0, "stiffness": {field: 0.001}}
    if field.startswith("k_high"):
        plan["stiffness"]["k_low_" + field[7:]] = 0.001
    loc, msg = _detail(api.post("/api/plans", json=plan))
    assert loc[:2] == ["body", "stiffness"] and "outside the plausible range" in msg, (loc, msg)
    assert f"soft {field}" not in [p["name"] for p in api.get("/api/plans").json()]


def test_the_plausible_stiffness_is_accepted_to_its_ends_and_documented(
    api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    patient, _maps = patient_with_maps
    for stiffness in ({"k_high_pos": 100.0, "k_low_pos": 100.0, "k_high_rot": 5.0, "k_low_rot": 5.0},
                      {"k_high_pos": 3000.0, "k_high_rot": 150.0}):  # fmt: skip
        r = api.post("/api/sessions", json=_session(patient, stiffness=stiffness))
        assert r.status_code == 201, r.text
        assert {k: r.json()["stiffness"][k] for k in stiffness} == stiffness
    options = api.get("/api/options").json()["stiffness"]
    pos, rot = (100.0, 3000.0), (5.0, 150.0)
    expected = {"k_high_pos": pos, "k_low_pos": pos, "k_high_rot": rot, "k_low_rot": rot}
    assert {k: (v["low"], v["high"]) for k, v in options.items()} == expected
    schema = api.get("/openapi.json").json()["components"]["schemas"]["Stiffness"]["properties"]
    low_pos = schema["k_low_pos"]["anyOf"][0]
    assert (low_pos["minimum"], low_pos["maximum"]) == (100.0, 3000.0)


def test_a_stored_session_and_plan_with_a_stiffness_below_the_floor_still_load(
    server: Any, api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    """The floors bound what the API takes; records from before them (any stiffness > 0) still list."""
    import sqlite3

    patient, _maps = patient_with_maps
    session = api.post("/api/sessions", json=_session(patient)).json()
    plan = {"name": "old soft plan", "patient_id": patient["id"], "duration_s": 30.0}
    plan_id = api.post("/api/plans", json=plan).json()["id"]
    soft = json.dumps({"k_low_pos": 0.001, "k_high_pos": 0.002, "k_low_rot": 0.001})
    with sqlite3.connect(server.data_dir / "cuffguard.sqlite3") as db:
        db.execute("UPDATE sessions SET request = json_set(request, '$.stiffness', json(?)) WHERE id = ?",
                   (soft, session["id"]))  # fmt: skip
        db.execute("UPDATE plans SET stiffness = json(?) WHERE id = ?", (soft, plan_id))
    assert api.get(f"/api/sessions/{session['id']}").json()["stiffness"]["k_low_pos"] == 0.001
    assert api.get(f"/api/plans/{plan_id}").json()["stiffness"]["k_high_pos"] == 0.002
    # a new session from that plan is refused, naming the field
    loc, msg = _detail(api.post("/api/sessions", json=_session(patient, plan_id=plan_id)))
    assert "stiffness" in loc[-1] or "stiffness" in msg, (loc, msg)
    assert "outside the plausible range 100..3000 N/m" in msg, msg
