"""A server killed (SIGKILL) in the middle of writes: every acknowledged write is there after the restart, the
database is intact, and a half-received upload leaves no file and no record. Also: changing a password."""

from __future__ import annotations

import sqlite3
import threading
import time
from pathlib import Path

import httpx
import pytest
from api_server import ADMIN_PASSWORD, DEMO_MAPS, ServerProcess, login

pytest_plugins = ("conftest_api",)


@pytest.mark.exclusive_cpu  # its premise (more than 5 writes acknowledged in 1.5 s) is a rate of wall time
def test_a_crash_mid_write_loses_nothing_committed(tmp_path: Path) -> None:
    server = ServerProcess(tmp_path).start()
    acknowledged: list[str] = []
    stop = threading.Event()

    def write_thresholds(client: httpx.Client) -> None:
        i = 0
        while not stop.is_set():
            reason = f"change {i}"
            try:
                r = client.put("/api/patients/1/threshold", json={"overall_percent": 1.0 + i % 50, "reason": reason})
            except httpx.HTTPError:
                return  # the server is gone
            if r.status_code == 200:
                acknowledged.append(reason)
            i += 1

    def upload(client: httpx.Client) -> None:
        while not stop.is_set():
            try:
                with open(DEMO_MAPS, "rb") as f:
                    client.post("/api/patients/1/maps", files={"file": ("m.npz", f)})
            except httpx.HTTPError:
                return

    with login(server.url) as writer, login(server.url) as uploader:
        threads = [
            threading.Thread(target=write_thresholds, args=(writer,)),
            threading.Thread(target=upload, args=(uploader,)),
        ]
        for t in threads:
            t.start()
        time.sleep(1.5)
        server.kill()
        stop.set()
        for t in threads:
            t.join(timeout=30)
    assert len(acknowledged) > 5

    again = ServerProcess(tmp_path).start()
    try:
        with login(again.url) as c:
            reasons = [h["reason"] for h in c.get("/api/patients/1/threshold/history").json()]
            missing = set(acknowledged) - set(reasons)
            assert not missing, f"acknowledged but lost: {sorted(missing)[:5]}"
            rows = c.get("/api/patients/1/maps").json()
            for row in rows:  # every recorded map set has its complete file
                assert c.get(f"/api/patients/1/maps/{row['id']}/file").content == DEMO_MAPS.read_bytes()
    finally:
        again.stop()
    with sqlite3.connect(tmp_path / "cuffguard.sqlite3") as db:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        files = {name for (name,) in db.execute("SELECT file_name FROM strain_maps")}
    assert {p.name for p in (tmp_path / "maps").iterdir()} == files  # no orphans after the sweep
    assert list((tmp_path / "tmp").iterdir()) == []


def test_change_password(server: ServerProcess, api: httpx.Client) -> None:
    api.post("/api/users", json={"username": "pwuser", "password": "a first pass phrase", "role": "service"})
    with login(server.url, "pwuser", "a first pass phrase") as c:
        body = {"current_password": "wrong-one", "new_password": "then a second phrase"}
        assert c.put("/api/users/me/password", json=body).status_code == 401
        assert c.put("/api/users/me/password", json={**body, "new_password": "short"}).status_code == 422
        body["current_password"] = "a first pass phrase"
        assert c.put("/api/users/me/password", json=body).status_code == 204
        assert c.get("/api/users/me").status_code == 401  # the old token is revoked with the old password
    bad = httpx.post(f"{server.url}/api/auth/token", data={"username": "pwuser", "password": "a first pass phrase"})
    assert bad.status_code == 401
    with login(server.url, "pwuser", "then a second phrase") as c:
        assert c.get("/api/users/me").json()["username"] == "pwuser"
    assert "pwuser" in [u["username"] for u in api.get("/api/users").json()]
    assert (
        httpx.post(
            f"{server.url}/api/auth/token", data={"username": "clinician", "password": ADMIN_PASSWORD}
        ).status_code
        == 200
    )
