"""Valid JSON that is not sense, against a real server (issue 12, section 3): NaN, Infinity, -Infinity, 1e999 or a
lone surrogate anywhere in a JSON body is a 422 naming the field (not a 500 and a reset connection), nothing is
stored, and no 422 echoes a password."""

from __future__ import annotations

import httpx
import pytest
from api_server import ADMIN_PASSWORD, ServerProcess, patient_body

pytest_plugins = ("conftest_api",)

JSON = {"Content-Type": "application/json"}


def _body(template: str, value: str) -> bytes:
    return template.replace("VALUE", value).encode()


@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity", "1e999", "-1e999"])
@pytest.mark.parametrize(
    ("method", "path", "template", "loc"),
    [
        ("POST", "/api/patients", None, ["body", "upper_arm_length_m"]),
        ("PUT", "/api/patients/1/threshold", '{"overall_percent": VALUE}', ["body", "overall_percent"]),
        (
            "PUT",
            "/api/patients/1/threshold",
            '{"overall_percent": 2, "per_tendon_percent": {"supraspinatus": VALUE}}',
            ["body", "per_tendon_percent", "supraspinatus"],
        ),
        (
            "POST",
            "/api/sessions",
            '{"patient_id": 1, "stiffness": {"k_high_pos": VALUE}}',
            ["body", "stiffness", "k_high_pos"],
        ),
        (
            "POST",
            "/api/sessions",
            '{"patient_id": 1, "mode": "fixed_ar", "mode_ar_deg": VALUE}',
            ["body", "mode_ar_deg"],
        ),
        ("POST", "/api/sessions", '{"patient_id": 1, "duration_s": VALUE}', ["body", "duration_s"]),
    ],
)
def test_non_finite_numbers_are_a_422_naming_the_field(
    api: httpx.Client, method: str, path: str, template: str | None, loc: list[str], value: str
) -> None:
    if template is None:  # a whole patient, its arm length not a number
        import json

        template = json.dumps(patient_body(upper_arm_length_m=1.0)).replace("1.0", "VALUE", 1)
    before = api.get("/api/patients").json()
    response = api.request(method, path, content=_body(template, value), headers=JSON)
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    assert error["loc"] == loc and "finite" in error["msg"] and "input" not in error
    assert api.get("/api/patients").json() == before  # nothing stored


@pytest.mark.parametrize(
    ("path", "body", "loc"),
    [
        ("/api/patients", None, ["body", "name"]),
        (
            "/api/patients/1/threshold",
            b'{"overall_percent": 2, "per_tendon_percent": {"\\udc00": 2}}',
            ["body", "per_tendon_percent", "(a key)"],
        ),
    ],
)
def test_a_lone_surrogate_is_a_422_naming_the_field(
    api: httpx.Client, path: str, body: bytes | None, loc: list[str]
) -> None:
    if body is None:
        import json

        body = json.dumps(patient_body(name="PLACEHOLDER")).replace("PLACEHOLDER", "Ann \\ud800e").encode()
    response = api.request("POST" if path == "/api/patients" else "PUT", path, content=body, headers=JSON)
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    assert error["loc"] == loc and "Unicode" in error["msg"]


def test_no_422_echoes_a_password(server: ServerProcess, api: httpx.Client) -> None:
    secret = "my-secret-pw\\ud800"
    response = httpx.post(
        f"{server.url}/api/auth/token", content=f'{{"username": "clinician", "password": "{secret}"}}', headers=JSON
    )
    assert response.status_code == 422 and response.json()["detail"][0]["loc"] == ["body", "password"]
    assert "my-secret-pw" not in response.text
    short = api.post("/api/users", json={"username": "shorty", "password": "hunter2", "role": "clinician"})
    assert short.status_code == 422, short.text
    assert "hunter2" not in short.text and any("password" in e["loc"] for e in short.json()["detail"])
    wrong_type = api.post("/api/users", json={"username": "shorty", "password": 12345678901, "role": "clinician"})
    assert wrong_type.status_code == 422 and "12345678901" not in wrong_type.text
    ok = httpx.post(f"{server.url}/api/auth/token", json={"username": "clinician", "password": ADMIN_PASSWORD})
    assert ok.status_code == 200  # JSON bodies without nonsense pass on untouched
