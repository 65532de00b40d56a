"""HTTP hygiene against a real server: security headers on every answer, no server banner, the API docs for
logged-in users, ?token= hidden in the access log without breaking it, and HTTPS from uvicorn itself."""

from __future__ import annotations

import asyncio
import datetime
import ipaddress
import ssl
import time
from collections.abc import Callable, Coroutine, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, TypeVar

import httpx
import pytest
from api_server import ServerProcess
from pydantic import SecretStr

from app.api.security_headers import PAGE_CSP, VIEWER_CSP
from app.core.config import Settings
from app.main import create_app

pytest_plugins = ("conftest_api",)

HEADERS = {
    "x-content-type-options": "nosniff",
    "x-frame-options": "SAMEORIGIN",
    "referrer-policy": "no-referrer",
}
T = TypeVar("T")


def _in_a_thread(make: Callable[[], Coroutine[Any, Any, T]]) -> T:
    """asyncio.run in a thread of its own (the browser tests leave an event loop in the main thread)."""
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(lambda: asyncio.run(make())).result()


def _check(response: httpx.Response, csp: str = PAGE_CSP) -> None:
    where = (response.request.method, str(response.url), response.status_code)
    for name, value in HEADERS.items():
        assert response.headers.get(name) == value, (where, name)
    assert response.headers.get("content-security-policy") == csp, where
    assert "server" not in response.headers, (where, response.headers.get("server"))


def test_every_kind_of_answer_has_the_security_headers_and_no_banner(server: ServerProcess, api: httpx.Client) -> None:
    anonymous = httpx.Client(base_url=server.url, timeout=30)
    answers = [
        anonymous.get("/"), anonymous.get("/patient/1"), anonymous.get("/docs"), anonymous.get("/web/style.css"),
        anonymous.get("/docs/assets/swagger-ui.css"), anonymous.get("/no/such/page"), anonymous.get("/api/users/me"),
        anonymous.post("/api/patients", content=b"x" * (2 << 20)),  # the request gate's 401
        api.post("/api/patients", content=b"{" + b" " * (2 << 20) + b"}", headers={"content-type": "application/json"}),
        api.get("/api/users/me"), api.get("/openapi.json"), api.post("/api/patients", json={"name": ""}),
    ]  # fmt: skip
    assert [r.status_code for r in answers] == [200, 200, 200, 200, 200, 404, 401, 401, 413, 200, 200, 422]
    for response in answers:
        _check(response)
    viewer = anonymous.get("/api/sessions/1/viewer/")  # 401 without a token, with the 3D view's policy
    assert viewer.status_code == 401
    _check(viewer, VIEWER_CSP)


def test_the_schema_is_for_logged_in_users(server: ServerProcess, api: httpx.Client) -> None:
    assert httpx.get(f"{server.url}/openapi.json").status_code == 401
    bad = httpx.get(f"{server.url}/openapi.json", headers={"Authorization": "Bearer nonsense"})
    assert bad.status_code == 401
    assert "/api/auth/token" in api.get("/openapi.json").json()["paths"]
    page = httpx.get(f"{server.url}/docs")  # the page is a shell that logs in (web/docs.js): no inline script
    assert page.status_code == 200 and "/web/docs.js" in page.text and "<script>" not in page.text


def test_public_docs_open_the_schema(tmp_path: Path) -> None:
    async def fetch() -> int:
        password = SecretStr("docs-test-password-1")
        settings = Settings(data_dir=tmp_path / "data", admin_password=password, viewer_port=None, public_docs=True)
        app = create_app(settings)
        async with app.router.lifespan_context(app):
            async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://t") as client:
                return (await client.get("/openapi.json")).status_code

    assert _in_a_thread(fetch) == 200
    assert Settings.from_env({"CUFFGUARD_PUBLIC_DOCS": "1"}).public_docs
    assert not Settings.from_env({}).public_docs


def test_a_token_in_the_query_is_redacted_in_the_access_log(server: ServerProcess) -> None:
    marker = "sEcReTtOkEnValUe123"
    for path in ("/api/viewer", "/api/sessions/1/viewer/"):
        httpx.get(f"{server.url}{path}?token={marker}&x=1")
    deadline = time.monotonic() + 10
    while "viewer/?token=[redacted]&x=1" not in server.output() and time.monotonic() < deadline:
        time.sleep(0.05)
    out = server.output()
    assert '"GET /api/viewer?token=[redacted]&x=1 HTTP/1.1" 401' in out
    assert marker not in out
    assert "Logging error" not in out and "Traceback" not in out


def _self_signed(folder: Path) -> tuple[Path, Path]:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "127.0.0.1")])
    now = datetime.datetime.now(datetime.UTC)
    cert = (
        x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
        .serial_number(x509.random_serial_number()).not_valid_before(now).not_valid_after(now + datetime.timedelta(1))
        .add_extension(x509.SubjectAlternativeName([x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]), False)
        .sign(key, hashes.SHA256())
    )  # fmt: skip
    cert_path, key_path = folder / "cert.pem", folder / "key.pem"
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    key_path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                           serialization.NoEncryption()))  # fmt: skip
    return cert_path, key_path


@pytest.fixture
def https_server(tmp_path: Path) -> Iterator[tuple[ServerProcess, Path]]:
    cert, key = _self_signed(tmp_path)
    env = {"CUFFGUARD_VIEWER_PORT": "off"}
    proc = ServerProcess(tmp_path / "data", env, ("--ssl-certfile", str(cert), "--ssl-keyfile", str(key))).start()
    yield proc, cert
    proc.stop()


def test_https_with_certificates_given_to_uvicorn(https_server: tuple[ServerProcess, Path]) -> None:
    proc, cert = https_server
    assert proc.url.startswith("https://")
    answer = httpx.get(f"{proc.url}/", verify=ssl.create_default_context(cafile=str(cert)))
    assert answer.status_code == 200
    _check(answer)
    with pytest.raises(httpx.HTTPError):  # plain HTTP on the HTTPS port is not served
        httpx.get(proc.url.replace("https://", "http://") + "/", timeout=5)


def test_a_certificate_without_its_key_is_refused(tmp_path: Path) -> None:
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "app.cli", "serve", "--data", str(tmp_path / "d"), "--ssl-certfile", "cert.pem"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "--ssl-certfile and --ssl-keyfile go together" in done.stderr + done.stdout
    assert not (tmp_path / "d").exists()  # refused before anything was made
