"""Passwords (issue 12, section 3): weak ones refused everywhere an account gets one; the first start's one-time
password in an owner-only file, never in the server's output, and changed at first login before anything else."""

from __future__ import annotations

import stat
from pathlib import Path

import httpx
import pytest
from api_server import ServerProcess, login

from app.core.passwords import MIN_CHARS, password_problem

pytest_plugins = ("conftest_api",)

WEAK = ["12345678", "password", "aaaaaaaaaaaaaaaa", "passwordpassword", "qwertyuiopasdfgh", "123456789012345"]


@pytest.mark.parametrize("weak", WEAK)
def test_weak_passwords_are_refused_for_new_accounts(api: httpx.Client, weak: str) -> None:
    response = api.post("/api/users", json={"username": f"weak{len(weak)}x", "password": weak, "role": "service"})
    assert response.status_code == 422, response.text
    detail = response.json()["detail"][0]
    assert detail["loc"] == ["body", "password"] and "input" not in detail  # the password is not echoed
    assert weak not in detail["msg"]
    names = [u["username"] for u in api.get("/api/users").json()]
    assert f"weak{len(weak)}x" not in names


def test_the_rules_say_why() -> None:
    assert f"at least {MIN_CHARS} characters" in (password_problem("12345678", "x") or "")
    assert "most common passwords" in (password_problem("1qaz2wsx3edc4rfv", "x") or "")
    assert "too easy to guess" in (password_problem("abcabcabcabcabcabc", "x") or "")
    assert "account's name" in (password_problem("physio-anna-anna", "physio-anna") or "")
    assert password_problem("grey tram seven lemons", "physio-anna") is None  # a passphrase
    assert password_problem("Ünïcödé wörds ärë fïnë", "x") is None


def test_a_weak_new_password_is_refused(server: ServerProcess, api: httpx.Client) -> None:
    api.post("/api/users", json={"username": "pwrules", "password": "orange kettle on fire", "role": "service"})
    with login(server.url, "pwrules", "orange kettle on fire") as c:
        for weak in ("aaaaaaaaaaaaaaaa", "pwrules-pwrules!", "orange kettle on fire"):
            body = {"current_password": "orange kettle on fire", "new_password": weak}
            response = c.put("/api/users/me/password", json=body)
            assert response.status_code == 422 and response.json()["detail"][0]["loc"] == ["body", "new_password"]
            assert weak not in response.text
        assert c.get("/api/users/me").status_code == 200  # unchanged: the token still works


def test_the_one_time_password_is_in_an_owner_only_file_and_must_be_changed_first(tmp_path: Path) -> None:
    server = ServerProcess(tmp_path, env={"CUFFGUARD_ADMIN_PASSWORD": ""}).start()
    try:
        secret_file = tmp_path / "initial-admin-password"
        one_time = secret_file.read_text().strip()
        assert stat.S_IMODE(secret_file.stat().st_mode) == 0o600 and len(one_time) >= MIN_CHARS
        output = server.output()
        assert one_time not in output and str(secret_file) in output  # the console says where, never what
        token = httpx.post(f"{server.url}/api/auth/token", data={"username": "clinician", "password": one_time})
        assert token.status_code == 200 and token.json()["must_change_password"] is True
        headers = {"Authorization": f"Bearer {token.json()['access_token']}"}
        for method, path in (("GET", "/api/patients"), ("GET", "/api/users/me"), ("POST", "/api/sessions"),
                             ("GET", "/api/options"), ("GET", "/api/sessions/1")):  # fmt: skip
            r = httpx.request(method, f"{server.url}{path}", headers=headers, json={})
            assert r.status_code == 403 and "one-time password" in r.json()["detail"], (path, r.text)
        change = {"current_password": one_time, "new_password": "a password of my own choosing"}
        weak = httpx.put(
            f"{server.url}/api/users/me/password", headers=headers, json={**change, "new_password": "x" * 16}
        )
        assert weak.status_code == 422 and secret_file.exists()
        done = httpx.put(f"{server.url}/api/users/me/password", headers=headers, json=change)
        assert done.status_code == 204, done.text
        assert not secret_file.exists()  # no longer worth keeping
        assert httpx.get(f"{server.url}/api/patients", headers=headers).status_code == 401  # the old token: revoked
        with login(server.url, password=change["new_password"]) as c:
            assert c.get("/api/users/me").json()["username"] == "clinician"
            assert c.get("/api/patients").status_code == 200
        again = httpx.post(
            f"{server.url}/api/auth/token", data={"username": "clinician", "password": change["new_password"]}
        )
        assert again.json()["must_change_password"] is False
    finally:
        server.stop()


def test_a_password_the_operator_gives_counts_as_chosen(server: ServerProcess) -> None:
    """The tests' server (and the README's run command) start with CUFFGUARD_ADMIN_PASSWORD: no forced change."""
    assert not (server.data_dir / "initial-admin-password").exists()
    with login(server.url) as c:
        assert c.get("/api/patients").status_code == 200


def test_a_weak_admin_password_given_by_the_operator_keeps_the_server_from_starting(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="the server did not start") as failed:
        ServerProcess(tmp_path, env={"CUFFGUARD_ADMIN_PASSWORD": "abcd1234abcd1234"}).start(timeout_s=60)
    assert "CUFFGUARD_ADMIN_PASSWORD: this password is too easy to guess" in str(failed.value)
    assert "abcd1234abcd1234" not in str(failed.value)
