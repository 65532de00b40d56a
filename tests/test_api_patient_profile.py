"""The patient profile's identifiers over the REST API of a real server (issue 13, section 4): record number, date
of birth, diagnosis, surgery date and responsible clinician validated at the boundary (422 naming the field, 409
for a record number another patient has); the list searched, sorted and filtered; archived patients start no
session; a patient account sees only its own patient and sessions; the session log names the patient by id
unless the server's setting says otherwise (section 5)."""

from __future__ import annotations

import itertools
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import pytest
from api_server import DEMO_MAPS, ServerProcess, login, patient_body
from test_api_sessions import wait_status

from controller.logs import open_log

pytest_plugins = ("conftest_api",)
ENDED = ("finished", "failed", "safe_state")
# a short simulated session, as fast as it goes
QUICK = {"scenario": "exp3", "realtime": False, "duration_s": 0.5, "rate_hz": 200.0}
PASSWORD = "a-long-enough-test-password"
_numbers = itertools.count(1)


def unique(prefix: str) -> str:
    """A text no other test on the shared server uses."""
    return f"{prefix}{datetime.now(UTC).strftime('%H%M%S%f')}{next(_numbers)}"


def create(api: httpx.Client, **fields: Any) -> dict[str, Any]:
    response = api.post("/api/patients", json=patient_body(**fields))
    assert response.status_code == 201, response.text
    return dict(response.json())


def account(api: httpx.Client, role: str, patient_id: int | None = None) -> dict[str, Any]:
    body = {"username": unique(role), "password": PASSWORD, "role": role, "patient_id": patient_id}
    response = api.post("/api/users", json=body)
    assert response.status_code == 201, response.text
    return dict(response.json())


def with_maps(api: httpx.Client, patient: dict[str, Any]) -> None:
    with open(DEMO_MAPS, "rb") as f:
        assert api.post(f"/api/patients/{patient['id']}/maps", files={"file": ("demo.npz", f)}).status_code == 201


def test_the_identifiers_are_stored_and_shown(api: httpx.Client) -> None:
    clinician = account(api, "clinician")
    number = unique("MRN-")
    made = create(
        api, record_number=f"  {number}  ", date_of_birth="1961-04-30", diagnosis=" full-thickness supraspinatus tear ",
        surgery_date="2026-11-02", responsible_clinician_id=clinician["id"],
    )  # fmt: skip
    assert made["record_number"] == number  # trimmed
    assert made["date_of_birth"] == "1961-04-30" and made["surgery_date"] == "2026-11-02"
    assert made["diagnosis"] == "full-thickness supraspinatus tear"
    assert made["responsible_clinician_id"] == clinician["id"]
    assert made["responsible_clinician"] == clinician["username"]
    assert made["last_session_at"] is None
    assert api.get(f"/api/patients/{made['id']}").json() == made
    # a partial update changes only what it names; null clears an identifier
    changed = api.patch(f"/api/patients/{made['id']}", json={"record_number": None, "diagnosis": "massive tear"})
    assert changed.status_code == 200, changed.text
    assert changed.json()["record_number"] is None and changed.json()["diagnosis"] == "massive tear"
    assert changed.json()["date_of_birth"] == "1961-04-30"
    # a profile without them: none
    plain = create(api)
    assert [plain[k] for k in ("record_number", "date_of_birth", "surgery_date", "responsible_clinician_id")] == [
        None
    ] * 4
    assert plain["diagnosis"] == ""
    assert any(c["id"] == clinician["id"] for c in api.get("/api/clinicians").json())


TODAY = datetime.now(UTC).date()


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("record_number", "   ", "at least 1 character"),
        ("record_number", "X" * 41, "at most 40"),
        ("record_number", "MRN\x001", "control characters"),
        ("record_number", 12345, "string"),
        ("date_of_birth", (TODAY + timedelta(days=2)).isoformat(), "in the future"),
        ("date_of_birth", "1890-01-01", "more than 120 years ago"),
        ("date_of_birth", "1980-02-30", "date"),
        ("date_of_birth", "30.04.1961", "date"),
        ("surgery_date", (TODAY + timedelta(days=400)).isoformat(), "more than a year ahead"),
        ("surgery_date", "1950-01-01", "before the date of birth"),
        ("diagnosis", "x" * 301, "at most 300"),
        ("diagnosis", "tear\nrepair", "control characters"),
        ("responsible_clinician_id", 999999, "no such account"),
        ("responsible_clinician_id", True, "integer"),
    ],
)
def test_a_bad_identifier_gets_422_naming_the_field_and_stores_nothing(
    api: httpx.Client, field: str, value: object, words: str
) -> None:
    before = api.get("/api/patients", params={"archived": "include"}).json()
    body = {"date_of_birth": "1961-04-30", field: value}
    response = api.post("/api/patients", json=patient_body(**body))
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert detail[0]["loc"][-1] == field, detail
    assert words in detail[0]["msg"], detail
    assert api.get("/api/patients", params={"archived": "include"}).json() == before


def test_the_responsible_clinician_is_an_active_clinician_account(api: httpx.Client) -> None:
    own = create(api)
    service = account(api, "service")
    patient_account = account(api, "patient", own["id"])
    for user, words in ((service, "a service account"), (patient_account, "a patient account")):
        response = api.patch(f"/api/patients/{own['id']}", json={"responsible_clinician_id": user["id"]})
        assert response.status_code == 422, response.text
        assert response.json()["detail"][0]["loc"] == ["body", "responsible_clinician_id"]
        assert words in response.json()["detail"][0]["msg"]
    assert api.get(f"/api/patients/{own['id']}").json()["responsible_clinician_id"] is None


def test_a_partial_update_is_checked_with_the_stored_dates(api: httpx.Client) -> None:
    made = create(api, date_of_birth="1970-01-01", surgery_date="2026-10-01")
    early = api.patch(f"/api/patients/{made['id']}", json={"surgery_date": "1969-12-31"})
    assert early.status_code == 422 and early.json()["detail"][0]["loc"] == ["body", "surgery_date"]
    assert "before the date of birth (1970-01-01)" in early.json()["detail"][0]["msg"]
    assert api.patch(f"/api/patients/{made['id']}", json={"date_of_birth": "2026-10-02"}).status_code == 422
    assert api.get(f"/api/patients/{made['id']}").json() == made


def test_a_record_number_belongs_to_one_patient(api: httpx.Client) -> None:
    number = unique("H-")
    first = create(api, record_number=number)
    for other in (number, number.lower(), f" {number.upper()} "):
        response = api.post("/api/patients", json=patient_body(record_number=other))
        assert response.status_code == 409, response.text
        assert f"patient {first['id']}" in response.json()["detail"] and "record_number" in response.json()["detail"]
    second = create(api, record_number=unique("H-"))
    assert api.patch(f"/api/patients/{second['id']}", json={"record_number": number}).status_code == 409
    # its own number again is no conflict; an archived patient keeps its number
    assert api.patch(f"/api/patients/{first['id']}", json={"record_number": number}).status_code == 200
    assert api.post(f"/api/patients/{first['id']}/archive").status_code == 200
    refused = api.post("/api/patients", json=patient_body(record_number=number))
    assert refused.status_code == 409 and "(archived)" in refused.json()["detail"]
    # many patients without one
    assert create(api)["record_number"] is None and create(api)["record_number"] is None


def names(response: httpx.Response) -> list[str]:
    assert response.status_code == 200, response.text
    return [p["name"] for p in response.json()]


def test_search_sort_and_filter(api: httpx.Client) -> None:
    tag = unique("Tag")
    mine = account(api, "clinician")
    anna = create(api, name=f"anna {tag}", surgery_date="2026-09-01", record_number=unique("R-"))
    bert = create(api, name=f"Bert {tag}", surgery_date="2026-03-15", responsible_clinician_id=mine["id"])
    carl = create(api, name=f"Çarl {tag}")  # no surgery date
    dora = create(api, name=f"Dora {tag}", surgery_date="2026-06-01", responsible_clinician_id=mine["id"])
    assert api.post(f"/api/patients/{dora['id']}/archive").status_code == 200

    def listed(**params: str) -> list[str]:
        return names(api.get("/api/patients", params={"search": tag, **params}))

    # the search: any part of the name, any case; or of the record number
    assert listed() == [anna["name"], bert["name"], carl["name"]]
    assert names(api.get("/api/patients", params={"search": f"BERT {tag.upper()}"})) == [bert["name"]]
    assert names(api.get("/api/patients", params={"search": anna["record_number"].lower()})) == [anna["name"]]
    assert names(api.get("/api/patients", params={"search": f"çARL {tag}"})) == [carl["name"]]
    # the order: by name without case; by surgery date, patients without one last either way
    assert listed(sort="name") == [anna["name"], bert["name"], carl["name"]]
    assert listed(sort="-name") == [carl["name"], bert["name"], anna["name"]]
    assert listed(sort="surgery_date") == [bert["name"], anna["name"], carl["name"]]
    assert listed(sort="-surgery_date") == [anna["name"], bert["name"], carl["name"]]
    # archived: hidden by default, shown with include (or the older include_archived=true), alone with only
    assert listed(archived="include", sort="surgery_date") == [bert["name"], dora["name"], anna["name"], carl["name"]]
    assert listed(include_archived="true") == [anna["name"], bert["name"], carl["name"], dora["name"]]
    assert listed(archived="only") == [dora["name"]]
    # the responsible clinician's patients
    assert listed(clinician_id=str(mine["id"])) == [bert["name"]]
    assert listed(clinician_id=str(mine["id"]), archived="include") == [bert["name"], dora["name"]]


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"sort": "age"}, "sort"),
        ({"archived": "yes"}, "archived"),
        ({"search": "x" * 101}, "search"),
        ({"clinician_id": "1.0"}, "clinician_id"),
        ({"clinician_id": "0"}, "clinician_id"),
    ],
)
def test_a_bad_list_query_gets_422_naming_it(api: httpx.Client, params: dict[str, str], field: str) -> None:
    response = api.get("/api/patients", params=params)
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"] == ["query", field]


def test_an_archived_patient_starts_no_session_and_the_last_session_sorts(
    server: ServerProcess, api: httpx.Client
) -> None:
    tag = unique("Sess")
    ran = create(api, name=f"Ran {tag}", threshold={"overall_percent": 2.4})
    never = create(api, name=f"Never {tag}")
    with_maps(api, ran)
    created = api.post("/api/sessions", json=QUICK | {"patient_id": ran["id"]}).json()
    assert api.post(f"/api/patients/{ran['id']}/archive").status_code == 200
    # archived: no new session, and the one created before cannot start
    again = api.post("/api/sessions", json=QUICK | {"patient_id": ran["id"]})
    assert again.status_code == 409 and "archived" in again.json()["detail"]
    start = api.post(f"/api/sessions/{created['id']}/start")
    assert start.status_code == 409 and "archived" in start.json()["detail"], start.text
    assert api.get(f"/api/sessions/{created['id']}").json()["status"] == "created"
    # restored: it starts
    assert api.post(f"/api/patients/{ran['id']}/restore").json()["archived"] is False
    assert api.post(f"/api/sessions/{created['id']}/start").status_code == 200
    ended = wait_status(api, created["id"], ENDED, timeout_s=90)

    listed = api.get("/api/patients", params={"search": tag, "sort": "-last_session"}).json()
    assert [p["name"] for p in listed] == [ran["name"], never["name"]]  # never had one: last
    assert listed[0]["last_session_at"] == api.get(f"/api/patients/{ran['id']}").json()["last_session_at"]
    assert datetime.fromisoformat(listed[0]["last_session_at"]) == datetime.fromisoformat(ended["started_at"])
    assert listed[0]["last_session_at"].endswith(("+00:00", "Z"))  # UTC
    assert [p["name"] for p in api.get("/api/patients", params={"search": tag, "sort": "last_session"}).json()] == [
        ran["name"], never["name"],
    ]  # fmt: skip

    # the session log names the patient by id, not by name (the server's default)
    log = open_log(Path(server.data_dir) / "sessions" / f"{created['id']}.mcap")
    assert log.session["profile"] == f"patient {ran['id']}"
    assert log.config["patient"]["name"] == f"patient {ran['id']}"
    assert tag.encode() not in (Path(server.data_dir) / "sessions" / f"{created['id']}.mcap").read_bytes()


def test_a_patient_account_sees_only_its_own_patient_and_sessions(server: ServerProcess, api: httpx.Client) -> None:
    tag = unique("Own")
    own = create(api, name=f"Own {tag}", threshold={"overall_percent": 2.4})
    other = create(api, name=f"Other {tag}", threshold={"overall_percent": 2.4})
    with_maps(api, own)
    with_maps(api, other)
    sessions = {p["id"]: api.post("/api/sessions", json=QUICK | {"patient_id": p["id"]}).json() for p in (own, other)}
    user = account(api, "patient", own["id"])
    with login(server.url, user["username"], PASSWORD) as me:
        for params in ({}, {"archived": "include"}, {"search": tag}, {"sort": "-name"}, {"search": "Other"}):
            shown = [p["id"] for p in me.get("/api/patients", params=params).json()]
            assert shown in ([own["id"]], []), params
            assert other["id"] not in shown
        mine = me.get("/api/sessions")
        assert mine.status_code == 200, mine.text
        assert {s["patient_id"] for s in mine.json()} == {own["id"]}
        assert sessions[own["id"]]["id"] in [s["id"] for s in mine.json()]
        assert me.get("/api/sessions", params={"patient_id": own["id"]}).status_code == 200
        assert me.get("/api/sessions", params={"patient_id": other["id"]}).status_code == 403
        assert me.get(f"/api/patients/{other['id']}").status_code == 403
        assert me.get("/api/clinicians").status_code == 403
        assert me.post(f"/api/patients/{own['id']}/archive").status_code == 403
        assert me.patch(f"/api/patients/{own['id']}", json={"record_number": "X1"}).status_code == 403


def test_the_log_names_the_patient_where_the_setting_says_so(tmp_path: Path) -> None:
    server = ServerProcess(tmp_path / "data", env={"CUFFGUARD_LOG_PATIENT_NAME": "1"}).start()
    try:
        with login(server.url) as api:
            demo = api.get("/api/patients").json()[0]
            sid = api.post("/api/sessions", json=QUICK | {"patient_id": demo["id"]}).json()["id"]
            assert api.post(f"/api/sessions/{sid}/start").status_code == 200
            wait_status(api, sid, ENDED, timeout_s=90)
        log = open_log(tmp_path / "data" / "sessions" / f"{sid}.mcap")
        assert log.session["profile"] == demo["name"] == "Demo Patient"
    finally:
        server.stop()


def test_the_setting_as_a_flag_and_its_help() -> None:
    from app.cli import build_parser
    from app.core.config import Settings

    args = build_parser().parse_args(["serve", "--log-patient-name"])
    assert args.log_patient_name is True
    assert build_parser().parse_args(["serve"]).log_patient_name is None
    assert Settings.from_env({}).log_patient_name is False
    assert Settings.from_env({"CUFFGUARD_LOG_PATIENT_NAME": "0"}).log_patient_name is False
    assert Settings.from_env({"CUFFGUARD_LOG_PATIENT_NAME": "1"}).log_patient_name is True


def test_identifier_changes_are_in_the_audit_trail(api: httpx.Client) -> None:
    made = create(api, record_number=unique("AUD-"), date_of_birth="1965-05-05")
    changed = api.patch(f"/api/patients/{made['id']}", json={"surgery_date": "2026-08-08", "record_number": None})
    assert changed.status_code == 200, changed.text
    entries = api.get("/api/audit", params={"patient_id": made["id"], "action": "patient"}).json()
    created = next(e for e in entries if e["action"] == "patient.create")
    assert created["new"]["record_number"] == made["record_number"] and created["new"]["date_of_birth"] == "1965-05-05"
    update = next(e for e in entries if e["action"] == "patient.update")
    assert update["old"] == {"record_number": made["record_number"], "surgery_date": None}
    assert update["new"] == {"record_number": None, "surgery_date": "2026-08-08"}
    assert update["who"] == "clinician"
