"""The 3D view behind the server's authentication (issue 12): viser listens on 127.0.0.1 only, and its page and
WebSocket are reached through /api/sessions/{id}/viewer/ with the session's access rules, only while the view
shows that session."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import httpx
import pytest
import viser
from api_server import ServerProcess, login, stopped_after
from test_api_sessions import DEMO, token_of
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect
from websockets.typing import Subprotocol

from app.core.origins import FOXGLOVE_WEB_APP

pytest_plugins = ("conftest_api",)

FAST = {**DEMO, "realtime": False, "duration_s": 600.0}
PROTOCOL = [Subprotocol(f"viser-v{viser.__version__}")]  # what viser's client asks for


def listening_addresses(port: int) -> set[str]:
    """The local addresses of the TCP sockets listening on `port` (IPv4 and IPv6, from /proc/net)."""
    out: set[str] = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, port_hex = local.rsplit(":", 1)
            if state == "0A" and int(port_hex, 16) == port:  # LISTEN
                out.add(address)
    return out


def test_the_3d_view_is_reached_only_through_the_api_with_the_sessions_rules(
    api: httpx.Client, server: ServerProcess, patient_with_maps: tuple[dict, dict]
) -> None:
    port = api.get("/api/viewer").json()["port"]
    assert listening_addresses(port) == {"0100007F"}  # 127.0.0.1 and nothing else
    sid = api.post("/api/sessions", json=FAST).json()["id"]
    patient, _ = patient_with_maps
    other = api.post("/api/sessions", json={**FAST, "patient_id": patient["id"], "threshold": {"overall_percent": 3}})
    other = other.json()["id"]
    api.post("/api/users", json={"username": "viewpat", "password": "long-enough-password", "role": "patient",
                                 "patient_id": patient["id"]})  # fmt: skip
    assert api.post(f"/api/sessions/{sid}/start").status_code == 200
    with stopped_after(api, sid):
        deadline = time.monotonic() + 60
        while api.get("/api/viewer").json()["session_id"] != sid:  # the view shows it once its telemetry comes
            assert time.monotonic() < deadline
            time.sleep(0.2)
        page = f"{server.url}/api/sessions/{sid}/viewer/"
        assert httpx.get(page).status_code == 401  # no token
        assert httpx.get(f"{page}?token=garbage").status_code == 401
        with login(server.url, "viewpat", "long-enough-password") as patient_client:
            assert patient_client.get(f"/api/sessions/{sid}/viewer/").status_code == 403  # another patient's
            assert patient_client.get("/api/viewer").json()["session_id"] is None  # not even which one
        assert api.get(f"/api/sessions/{other}/viewer/").status_code == 409  # may read it, but it is not shown
        shown = httpx.get(f"{page}?token={token_of(api)}")
        assert shown.status_code == 200 and shown.headers["content-type"].startswith("text/html")
        cookie = shown.headers["set-cookie"]
        assert "HttpOnly" in cookie and f"Path=/api/sessions/{sid}/viewer" in cookie and "SameSite=strict" in cookie
        socket_url = page.replace("http://", "ws://").rstrip("/")
        with connect(socket_url, additional_headers={"Cookie": cookie.split(";")[0]}, subprotocols=PROTOCOL,
                     open_timeout=10) as ws:  # fmt: skip
            assert ws.subprotocol == PROTOCOL[0]
            assert isinstance(ws.recv(timeout=20), bytes)  # viser's scene, relayed
        # no cookie; the cookie from a page of another origin, Foxglove's web app's too (allowed by the Foxglove
        # relay, which takes no cookie: this socket does, and allows no other origin)
        for headers, status in (({}, 401), ({"Cookie": cookie.split(";")[0], "Origin": "http://evil.example"}, 409),
                                ({"Cookie": cookie.split(";")[0], "Origin": FOXGLOVE_WEB_APP}, 409)):  # fmt: skip
            with pytest.raises(InvalidStatus) as refused:
                connect(socket_url, additional_headers=headers, subprotocols=PROTOCOL, open_timeout=10)
            assert refused.value.response.status_code == status, headers
        for address in {a for a in socket.gethostbyname_ex(socket.gethostname())[2] if not a.startswith("127.")}:
            with socket.socket() as s, pytest.raises(OSError):  # not on the machine's network address
                s.settimeout(2)
                s.connect((address, port))
