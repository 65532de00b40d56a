"""Account management by a clinician with the admin right, against a real server: a deactivated account's tokens
fail at once on REST and on an open WebSocket, a reactivated one logs in again; a reset password must be
changed at the next login; everyone changes their own password; what an admin may not do to themselves."""

from __future__ import annotations

import time
from typing import Any

import httpx
import pytest
import viser
from api_server import ServerProcess, login, stopped_after
from test_api_sessions import DEMO, live_url, receive, token_of
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

pytest_plugins = ("conftest_api",)

PASSWORD = "a long enough pass phrase"
VIEWER_PROTOCOL = [f"viser-v{viser.__version__}"]  # what viser's client asks for


def make(api: httpx.Client, name: str, role: str = "clinician", **more: Any) -> dict[str, Any]:
    response = api.post("/api/users", json={"username": name, "password": PASSWORD, "role": role, **more})
    assert response.status_code == 201, response.text
    return dict(response.json())


def token_login(server: ServerProcess, name: str, password: str) -> httpx.Response:
    return httpx.post(f"{server.url}/api/auth/token", data={"username": name, "password": password}, timeout=30)


def test_deactivated_tokens_fail_at_once_on_rest_and_websocket(api: httpx.Client, server: ServerProcess) -> None:
    user = make(api, "deact-clin")
    assert user["active"] is True and user["is_admin"] is False
    with login(server.url, "deact-clin", PASSWORD) as clin:
        sid = clin.post("/api/sessions", json={**DEMO, "realtime": False, "duration_s": 600.0}).json()["id"]
        with stopped_after(api, sid, timeout_s=120):
            with connect(live_url(server, sid, token_of(clin)), open_timeout=10) as ws:  # before the start
                assert clin.post(f"/api/sessions/{sid}/start").status_code == 200
                ws.recv(timeout=60)  # telemetry flows (the control process may take a while to start here)
                receive(ws, lambda m: len(m) >= 5)
                off = api.patch(f"/api/users/{user['id']}", json={"active": False})
                assert off.status_code == 200 and off.json()["active"] is False
                for path in ("/api/users/me", "/api/patients", f"/api/sessions/{sid}"):
                    assert clin.get(path).status_code == 401, path  # at once: the next request
                assert clin.post(f"/api/sessions/{sid}/pause").status_code == 401  # the safety lane too
                closed_at = time.monotonic()
                with pytest.raises(ConnectionClosed) as closed:  # the open stream is cut off within ~1 s
                    receive(ws, lambda m: False, timeout_s=30)
                assert closed.value.rcvd is not None and closed.value.rcvd.code == 1008
                assert time.monotonic() - closed_at < 10
            with pytest.raises((InvalidStatus, ConnectionClosed)):  # a new one is refused
                with connect(live_url(server, sid, token_of(clin)), open_timeout=10) as ws:
                    ws.recv(timeout=10)
    assert token_login(server, "deact-clin", PASSWORD).status_code == 401  # nor log in
    back = api.patch(f"/api/users/{user['id']}", json={"active": True})
    assert back.status_code == 200 and back.json()["active"] is True
    assert token_login(server, "deact-clin", PASSWORD).status_code == 200


def test_a_reset_password_must_be_changed_at_the_next_login(api: httpx.Client, server: ServerProcess) -> None:
    user = make(api, "reset-svc", "service")
    old_client = login(server.url, "reset-svc", PASSWORD)
    temporary = "temporary pass phrase 4"
    weak = api.patch(f"/api/users/{user['id']}", json={"password": "password1"})
    assert weak.status_code == 422 and "password" in weak.text
    reset = api.patch(f"/api/users/{user['id']}", json={"password": temporary})
    assert reset.status_code == 200 and reset.json()["must_change_password"] is True
    assert old_client.get("/api/users/me").status_code == 401  # tokens from before: gone
    assert token_login(server, "reset-svc", PASSWORD).status_code == 401
    fresh = token_login(server, "reset-svc", temporary)
    assert fresh.status_code == 200 and fresh.json()["must_change_password"] is True
    headers = {"Authorization": f"Bearer {fresh.json()['access_token']}"}
    with httpx.Client(base_url=server.url, headers=headers) as c:
        assert c.get("/api/patients").status_code == 403  # until it is changed
        body = {"current_password": temporary, "new_password": "my own pass phrase 7"}
        assert c.put("/api/users/me/password", json=body).status_code == 204
    with login(server.url, "reset-svc", "my own pass phrase 7") as c:
        assert c.get("/api/patients").status_code == 200
    old_client.close()
    actions = [e["action"] for e in api.get("/api/audit", params={"user": "clinician"}).json()
               if e["target"]["id"] == user["id"]]  # fmt: skip
    assert "user.password_reset" in actions
    mine = api.get("/api/audit", params={"user": "reset-svc", "action": "user"}).json()
    assert [e["action"] for e in mine] == ["user.password_change"]


def test_everyone_changes_their_own_password(api: httpx.Client, server: ServerProcess) -> None:
    make(api, "own-pw-clin")
    with login(server.url, "own-pw-clin", PASSWORD) as c:
        wrong = c.put("/api/users/me/password", json={"current_password": "nope", "new_password": "x" * 20})
        assert wrong.status_code == 401
        weak = c.put("/api/users/me/password", json={"current_password": PASSWORD, "new_password": "password123"})
        assert weak.status_code == 422 and "new_password" in weak.text
        ok = c.put("/api/users/me/password", json={"current_password": PASSWORD, "new_password": "brand new phrase 2"})
        assert ok.status_code == 204
        assert c.get("/api/users/me").status_code == 401  # log in again
    assert token_login(server, "own-pw-clin", "brand new phrase 2").status_code == 200


def test_what_admins_may_and_may_not_do(api: httpx.Client, server: ServerProcess) -> None:
    me = api.get("/api/users/me").json()
    assert me["is_admin"] is True  # the first start's account
    assert api.patch(f"/api/users/{me['id']}", json={"active": False}).status_code == 409
    assert api.patch(f"/api/users/{me['id']}", json={"is_admin": False}).status_code == 409
    assert api.patch(f"/api/users/{me['id']}", json={"password": "my own new phrase 5"}).status_code == 409
    assert api.get("/api/users/me").status_code == 200  # nothing changed: still logged in
    other = make(api, "second-admin")
    assert api.patch(f"/api/users/{other['id']}", json={"is_admin": True}).json()["is_admin"] is True
    with login(server.url, "second-admin", PASSWORD) as c:  # a second admin manages accounts too
        made = c.post("/api/users", json={"username": "by-second", "password": PASSWORD, "role": "service"})
        assert made.status_code == 201
        svc = made.json()
        bad = c.patch(f"/api/users/{svc['id']}", json={"is_admin": True})
        assert bad.status_code == 422 and "clinician" in bad.text
        assert c.patch(f"/api/users/{svc['id']}", json={"role": "clinician"}).status_code == 422  # not a field
        assert c.patch("/api/users/999999", json={"active": False}).status_code == 404
    assert api.patch(f"/api/users/{other['id']}", json={"is_admin": False}).json()["is_admin"] is False
    with login(server.url, "second-admin", PASSWORD) as c:
        assert c.patch(f"/api/users/{svc['id']}", json={"active": False}).status_code == 403
        assert c.get("/api/users").status_code == 200  # a clinician still lists the accounts


def test_a_deactivated_accounts_3d_view_socket_is_closed(api: httpx.Client, server: ServerProcess) -> None:
    make(api, "view-clin")
    sid = api.post("/api/sessions", json={**DEMO, "realtime": False, "duration_s": 600.0}).json()["id"]
    assert api.post(f"/api/sessions/{sid}/start").status_code == 200
    with stopped_after(api, sid, timeout_s=120):
        deadline = time.monotonic() + 120
        while api.get("/api/viewer").json()["session_id"] != sid:  # the view shows it once its telemetry comes
            assert time.monotonic() < deadline
            time.sleep(0.2)
        with login(server.url, "view-clin", PASSWORD) as clin:
            page = f"{server.url}/api/sessions/{sid}/viewer/"
            cookie = httpx.get(f"{page}?token={token_of(clin)}").headers["set-cookie"].split(";")[0]
            socket_url = page.replace("http://", "ws://").rstrip("/")
            with connect(socket_url, additional_headers={"Cookie": cookie}, subprotocols=VIEWER_PROTOCOL,
                         open_timeout=10) as ws:  # fmt: skip
                assert isinstance(ws.recv(timeout=20), bytes)  # viser's scene, relayed
                assert api.patch(f"/api/users/{clin.get('/api/users/me').json()['id']}",
                                 json={"active": False}).status_code == 200  # fmt: skip
                with pytest.raises(ConnectionClosed) as closed:
                    deadline = time.monotonic() + 30
                    while time.monotonic() < deadline:
                        ws.recv(timeout=30)
                assert closed.value.rcvd is not None and closed.value.rcvd.code == 1008
