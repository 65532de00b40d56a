"""Logins rate limited per account and per address, with a lockout a clinician lifts (audited), and safety
commands that never wait behind logins; against a server of their own (its limits are in memory, and the
address block would stop the other tests' logins from 127.0.0.1).

Addresses are set with X-Forwarded-For, which uvicorn takes from a proxy on 127.0.0.1 (docs/security.md)."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from api_server import ServerProcess, login

from app.core.login_limits import LoginLimits

pytest_plugins = ("conftest_api",)
LIMITS = LoginLimits()


@pytest.fixture(scope="module")
def own_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    proc = ServerProcess(tmp_path_factory.mktemp("login-limits")).start()
    yield proc
    proc.stop()


@pytest.fixture(scope="module")
def admin(own_server: ServerProcess) -> Iterator[httpx.Client]:
    with login(own_server.url) as client:
        yield client


def _login(url: str, username: str, password: str, address: str) -> httpx.Response:
    return httpx.post(
        f"{url}/api/auth/token", data={"username": username, "password": password},
        headers={"X-Forwarded-For": address}, timeout=120,
    )  # fmt: skip


def test_200_wrong_passwords_in_a_minute_are_answered_and_mostly_429(
    own_server: ServerProcess,
    admin: httpx.Client,  # logged in before the clinician's account is locked below
) -> None:
    def attempt(k: int) -> httpx.Response:
        return _login(own_server.url, "clinician" if k % 2 else f"nobody{k}", f"wrong-{k}", "10.0.0.1")

    started = time.monotonic()
    with ThreadPoolExecutor(20) as pool:
        answers = list(pool.map(attempt, range(200)))
    elapsed = time.monotonic() - started
    codes = [r.status_code for r in answers]
    assert set(codes) <= {401, 429}  # every one answered
    assert codes.count(401) <= LIMITS.address_failures  # the address is blocked after its failures
    assert codes.count(429) >= 200 - LIMITS.address_failures
    refused = next(r for r in answers if r.status_code == 429)
    assert 1 <= int(refused.headers["retry-after"]) <= LIMITS.account_lock_s
    assert elapsed < 60, elapsed  # in the minute (at most 20 argon2 checks were made)
    # the clinician's account was among them: locked after 5 failures, so even its password is refused now
    right = _login(own_server.url, "clinician", "test-clinician-pw-1", "10.0.0.2")
    assert right.status_code == 429 and "locked" in right.json()["detail"]


def test_an_account_lockout_is_listed_and_lifted_by_a_clinician_and_audited(
    own_server: ServerProcess, admin: httpx.Client
) -> None:
    for name, role in (("locked1", "clinician"), ("robot2", "service")):
        made = admin.post("/api/users", json={"username": name, "password": "a long password 1", "role": role})
        assert made.status_code == 201, made.text
    for k in range(LIMITS.account_failures):  # from different addresses: the account's own limit
        assert _login(own_server.url, "locked1", f"wrong-{k}", f"10.1.0.{k}").status_code == 401
    refused = _login(own_server.url, "locked1", "a long password 1", "10.1.0.99")
    assert refused.status_code == 429 and "locked after 5 failed logins" in refused.json()["detail"]
    assert LIMITS.account_lock_s - 60 <= int(refused.headers["retry-after"]) <= LIMITS.account_lock_s
    locks = {lock["username"]: lock for lock in admin.get("/api/auth/lockouts").json()}
    assert locks["locked1"]["failures"] == LIMITS.account_failures

    with login(own_server.url, "robot2", "a long password 1") as service:
        assert service.delete("/api/auth/lockouts/locked1").status_code == 403  # clinicians only
    assert admin.delete("/api/auth/lockouts/locked1").status_code == 204
    assert admin.delete("/api/auth/lockouts/locked1").status_code == 404  # not locked any more
    assert _login(own_server.url, "locked1", "a long password 1", "10.1.0.99").status_code == 200

    lines = (own_server.data_dir / "audit.jsonl").read_text().splitlines()
    events = [json.loads(line) for line in lines]
    assert any(e["event"] == "account locked" and e["username"] == "locked1" for e in events)
    lifted = [e for e in events if e["event"] == "lockout lifted" and e["username"] == "locked1"]
    assert lifted and lifted[0]["by"] == "clinician"
    assert (own_server.data_dir / "audit.jsonl").stat().st_mode & 0o777 == 0o600
    # and in the store's audit trail (GET /api/audit): the lockout by the server, the lift by the clinician
    trail = [e for e in admin.get("/api/audit", params={"action": "login"}).json()
             if (e["detail"] or {}).get("username") == "locked1"]  # fmt: skip
    kinds = [(e["action"], e["who"]) for e in reversed(trail)]
    assert kinds.count(("login.failed", "locked1")) == LIMITS.account_failures
    assert ("login.locked", "server") in kinds and kinds[-1] == ("login.unlocked", "clinician")
