"""Authentication and roles against a real server: 401 without a valid token, 403 for the wrong role."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import httpx
import jwt
import pytest
from api_server import DEMO_MAPS, ServerProcess, login, patient_body

pytest_plugins = ("conftest_api",)


def test_every_api_endpoint_needs_a_token(server: ServerProcess, api: httpx.Client) -> None:
    assert httpx.get(f"{server.url}/openapi.json").status_code == 401  # the schema too (CUFFGUARD_PUBLIC_DOCS)
    schema = api.get("/openapi.json").json()
    for path, methods in schema["paths"].items():
        if path == "/api/auth/token":
            continue
        concrete = path.replace("{patient_id}", "1").replace("{map_id}", "1").replace("{job_id}", "1")
        for method in methods:
            r = httpx.request(method, f"{server.url}{concrete}")
            assert r.status_code == 401, (method, path, r.status_code)
            assert r.headers["www-authenticate"] == "Bearer"


def test_bad_and_expired_tokens_are_401(server: ServerProcess) -> None:
    secret = (server.data_dir / "secret_key").read_text()
    assert (server.data_dir / "secret_key").stat().st_mode & 0o777 == 0o600
    past = datetime.now(UTC) - timedelta(minutes=5)
    expired = jwt.encode({"sub": "1", "role": "clinician", "exp": past}, secret, algorithm="HS256")
    unstamped = jwt.encode(
        {"sub": "1", "role": "clinician", "exp": past + timedelta(hours=1)}, secret, algorithm="HS256"
    )
    forged = jwt.encode(
        {"sub": "1", "role": "clinician", "exp": past + timedelta(hours=1)}, "x" * 40, algorithm="HS256"
    )
    cases = ((expired, "expired"), (forged, "invalid"), ("garbage", "invalid"), (unstamped, "password changed"))
    for token, word in cases:
        r = httpx.get(f"{server.url}/api/patients", headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 401 and word in r.text


@pytest.fixture(scope="module")
def accounts(api: httpx.Client) -> dict[str, object]:
    own = api.post("/api/patients", json=patient_body(name="Own")).json()
    other = api.post("/api/patients", json=patient_body(name="Other")).json()
    with open(DEMO_MAPS, "rb") as f:
        maps = api.post(f"/api/patients/{own['id']}/maps", files={"file": ("m.npz", f)}).json()
    api.put(f"/api/patients/{own['id']}/threshold", json={"overall_percent": 2.4})
    for name, role, pid in (("pat1", "patient", own["id"]), ("robot1", "service", None)):
        r = api.post(
            "/api/users", json={"username": name, "password": "long-enough-password", "role": role, "patient_id": pid}
        )
        assert r.status_code == 201, r.text
    return {"own": own, "other": other, "maps": maps}


def test_patient_role_reads_only_its_own(server: ServerProcess, accounts: dict) -> None:
    own, other, maps = accounts["own"]["id"], accounts["other"]["id"], accounts["maps"]["id"]
    with login(server.url, "pat1", "long-enough-password") as c:
        assert [p["id"] for p in c.get("/api/patients").json()] == [own]
        for path in (f"/api/patients/{own}", f"/api/patients/{own}/maps", f"/api/patients/{own}/maps/{maps}/file",
                     f"/api/patients/{own}/threshold", f"/api/patients/{own}/zones"):  # fmt: skip
            assert c.get(path).status_code == 200, path
        for path in (f"/api/patients/{other}", f"/api/patients/{other}/maps", f"/api/patients/{other}/threshold"):
            assert c.get(path).status_code == 403, path
        assert c.patch(f"/api/patients/{own}", json={"notes": "mine"}).status_code == 403
        assert c.put(f"/api/patients/{own}/threshold", json={"overall_percent": 9.0}).status_code == 403
        assert c.delete(f"/api/patients/{own}/maps/{maps}").status_code == 403
        assert c.post("/api/patients", json=patient_body()).status_code == 403
        assert c.get("/api/users").status_code == 403
        assert c.get("/api/users/me").json()["role"] == "patient"


def test_service_role_reads_patients_but_does_not_write(server: ServerProcess, accounts: dict) -> None:
    other = accounts["other"]["id"]
    with login(server.url, "robot1", "long-enough-password") as c:
        assert c.get(f"/api/patients/{other}").status_code == 200
        assert len(c.get("/api/patients").json()) >= 2
        assert c.patch(f"/api/patients/{other}", json={"notes": "x"}).status_code == 403
        assert c.post(f"/api/patients/{other}/archive").status_code == 403
        assert (
            c.post("/api/users", json={"username": "x", "password": "12345678", "role": "clinician"}).status_code == 403
        )


def test_user_input_is_validated(api: httpx.Client) -> None:
    bad = [
        {"username": "p2", "password": "long-enough-password", "role": "patient"},  # no patient_id
        {"username": "s2", "password": "short", "role": "service"},
        {"username": "../x", "password": "long-enough-password", "role": "service"},
        {"username": "s3", "password": "long-enough-password", "role": "root"},
        {"username": "p3", "password": "long-enough-password", "role": "patient", "patient_id": 999999},
    ]
    for body in bad:
        assert api.post("/api/users", json=body).status_code == 422, body
    assert (
        api.post(
            "/api/users", json={"username": "clinician", "password": "long-enough-password", "role": "service"}
        ).status_code
        == 409
    )
