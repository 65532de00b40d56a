"""Patients over the REST API of a real server: login, create, read, list, partial update, archive; bad input."""

from __future__ import annotations

import httpx
import pytest
from api_server import ADMIN_PASSWORD, ServerProcess, patient_body

pytest_plugins = ("conftest_api",)


def test_login_form_and_json(server: ServerProcess) -> None:
    form = httpx.post(f"{server.url}/api/auth/token", data={"username": "clinician", "password": ADMIN_PASSWORD})
    js = httpx.post(f"{server.url}/api/auth/token", json={"username": "clinician", "password": ADMIN_PASSWORD})
    for r in (form, js):
        assert r.status_code == 200, r.text
        assert r.json()["token_type"] == "bearer" and r.json()["role"] == "clinician"
    wrong = httpx.post(f"{server.url}/api/auth/token", json={"username": "clinician", "password": "nope"})
    assert wrong.status_code == 401
    missing = httpx.post(f"{server.url}/api/auth/token", json={"username": "clinician"})
    assert missing.status_code == 422 and "password" in missing.text
    garbage = httpx.post(f"{server.url}/api/auth/token", content=b"{", headers={"content-type": "application/json"})
    assert garbage.status_code == 422


def test_demo_patient_is_there_on_first_start(api: httpx.Client) -> None:
    demo = [p for p in api.get("/api/patients").json() if p["name"] == "Demo Patient"]
    assert len(demo) == 1
    assert demo[0]["threshold"]["overall_percent"] == pytest.approx(2.4)
    maps = api.get(f"/api/patients/{demo[0]['id']}/maps").json()
    assert len(maps) == 1 and maps[0]["tendons"][0] == "supraspinatus"


def test_create_read_update_list(api: httpx.Client, patient: dict[str, object]) -> None:
    pid = patient["id"]
    assert patient["range_of_motion"]["ar_deg"] == {"low": -90.0, "high": 90.0}
    assert patient["threshold"] is None and patient["archived"] is False
    assert api.get(f"/api/patients/{pid}").json() == patient
    r = api.patch(f"/api/patients/{pid}", json={"body_mass_kg": 72.5, "notes": "week 2"})
    assert r.status_code == 200, r.text
    updated = r.json()
    assert updated["body_mass_kg"] == 72.5 and updated["notes"] == "week 2"
    assert updated["name"] == patient["name"] and updated["upper_arm_length_m"] == patient["upper_arm_length_m"]
    assert pid in [p["id"] for p in api.get("/api/patients").json()]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("upper_arm_length_m", 0.1),
        ("upper_arm_length_m", 0.6),
        ("body_mass_kg", 20.0),
        ("body_mass_kg", 300.0),
        ("affected_side", "both"),
        ("p_base_shoulder_m", [3.0, 0.0, 0.0]),
        ("p_base_shoulder_m", [0.0, 1.0]),
        ("R_base_shoulder", [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]),
        ("R_base_shoulder", [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        ("name", ""),
        ("range_of_motion", {"ar_deg": {"low": 10.0, "high": -10.0}}),
        ("range_of_motion", {"se_deg": {"low": 0.0, "high": 170.0}}),
        ("surprise", 1),
    ],
)
def test_bad_patient_gets_422_naming_the_field_and_stores_nothing(api: httpx.Client, field: str, value: object) -> None:
    before = api.get("/api/patients", params={"include_archived": True}).json()
    r = api.post("/api/patients", json=patient_body(**{field: value}))
    assert r.status_code == 422, r.text
    assert field in str([e["loc"] for e in r.json()["detail"]])
    assert api.get("/api/patients", params={"include_archived": True}).json() == before


def test_bad_partial_update_gets_422_and_changes_nothing(api: httpx.Client, patient: dict[str, object]) -> None:
    pid = patient["id"]
    for body in ({"body_mass_kg": 1000}, {"name": None}, {"range_of_motion": {"pe_deg": {"low": -40, "high": 10}}}):
        r = api.patch(f"/api/patients/{pid}", json=body)
        assert r.status_code == 422, (body, r.text)
        assert next(iter(body)) in str(r.json()["detail"])
    assert api.get(f"/api/patients/{pid}").json() == patient


def test_archive_hides_and_freezes_then_restore(api: httpx.Client, patient: dict[str, object]) -> None:
    pid = patient["id"]
    assert api.post(f"/api/patients/{pid}/archive").json()["archived"] is True
    assert pid not in [p["id"] for p in api.get("/api/patients").json()]
    assert pid in [p["id"] for p in api.get("/api/patients", params={"include_archived": True}).json()]
    assert api.patch(f"/api/patients/{pid}", json={"notes": "x"}).status_code == 409
    assert api.put(f"/api/patients/{pid}/threshold", json={"overall_percent": 3.0}).status_code == 409
    assert api.get(f"/api/patients/{pid}").status_code == 200
    assert api.post(f"/api/patients/{pid}/restore").json()["archived"] is False
    assert api.patch(f"/api/patients/{pid}", json={"notes": "back"}).status_code == 200


def test_unknown_patient_is_404(api: httpx.Client) -> None:
    assert api.get("/api/patients/999999").status_code == 404
    assert api.get("/api/patients/0").status_code == 422
    assert api.get("/api/patients/99999999999999999999999").status_code == 422


def test_options_are_the_definitions_the_server_validates_with(api: httpx.Client) -> None:
    """GET /api/options gives the browser its lists and bounds from their one definition each."""
    from app.models.patient import PLACEMENT_FIELDS, PatientBase
    from controller.backends import SCENARIOS
    from controller.body_size import BODY_MASS_KG, UPPER_ARM_LENGTH_M
    from controller.control.modes import MODES
    from controller.maps import TENDONS
    from controller.zones import ZONE_METHODS

    options = api.get("/api/options").json()
    assert options["modes"] == list(MODES) and options["scenarios"] == list(SCENARIOS)
    assert options["zone_methods"] == list(ZONE_METHODS) and options["tendons"] == list(TENDONS)
    assert options["range_of_motion_deg"]["se"] == {"low": 0.0, "high": 144.0}
    assert (options["body_mass_kg"]["low"], options["body_mass_kg"]["high"]) == BODY_MASS_KG
    assert (options["upper_arm_length_m"]["low"], options["upper_arm_length_m"]["high"]) == UPPER_ARM_LENGTH_M
    # the bounds it names are the ones the API enforces
    low = api.post("/api/patients", json=patient_body(body_mass_kg=BODY_MASS_KG[0] - 0.5))
    assert low.status_code == 422 and "body_mass_kg" in low.text
    # every field the controller takes is a patient field (and the control profile sends exactly those)
    assert set(PLACEMENT_FIELDS) <= set(PatientBase.model_fields)
    assert "length_shoulder_to_ee_m" not in PatientBase.model_fields
