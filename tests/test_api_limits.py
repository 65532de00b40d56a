"""Bounded resources before authentication, against a real server: 401 and 413 from the headers, before the
body is read (app/api/request_gate.py), on raw sockets so that the test controls what is sent and when."""

from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path
from urllib.parse import urlsplit

import httpx
from api_server import ServerProcess
from maps_bombs import write_zip_bomb

pytest_plugins = ("conftest_api",)

MiB = 1 << 20


def _rss_bytes(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        line = next(line for line in f if line.startswith("VmRSS:"))
    return int(line.split()[1]) * 1024


class RawRequest:
    """One HTTP/1.1 request on its own socket; a thread reads the answer as soon as it comes."""

    def __init__(self, url: str, head: str) -> None:
        parts = urlsplit(url)
        self.sock = socket.create_connection((parts.hostname, parts.port), timeout=30)
        self.answer = b""
        self.answered = threading.Event()
        self.closed = threading.Event()
        self.sock.sendall(head.encode("latin-1"))
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        try:
            while chunk := self.sock.recv(65536):
                self.answer += chunk
                if self._complete():
                    self.answered.set()
        except OSError:
            pass
        self.answered.set()
        self.closed.set()

    def _complete(self) -> bool:
        head, sep, body = self.answer.partition(b"\r\n\r\n")
        if not sep:
            return False
        lengths = [
            line.split(b":", 1)[1] for line in head.lower().split(b"\r\n") if line.startswith(b"content-length:")
        ]
        return len(body) >= (int(lengths[0]) if lengths else 0)

    def send_until_answered(self, chunk: bytes, max_bytes: int) -> int:
        """Send `chunk` again and again until the answer comes, the server closes or `max_bytes` are sent; the
        bytes sent."""
        sent = 0
        try:
            while sent < max_bytes and not self.answered.is_set():
                self.sock.sendall(chunk)
                sent += len(chunk)
        except OSError:  # the server closed the connection: the rest of the body is refused
            pass
        return sent

    def status(self, timeout_s: float = 10.0) -> int:
        assert self.answered.wait(timeout_s), "no answer"
        return int(self.answer.split(b" ", 2)[1])

    def detail(self) -> str:
        return str(json.loads(self.answer.split(b"\r\n\r\n", 1)[1].decode() or "{}").get("detail", ""))

    def close(self) -> None:
        self.sock.close()


def _token(api: httpx.Client) -> str:
    return str(api.headers["authorization"]).split(" ", 1)[1]


def test_a_large_upload_with_no_token_gets_401_before_its_body(server: ServerProcess) -> None:
    head = (
        "POST /api/patients/1/maps HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
        f"Content-Length: {1_500_000_000}\r\n\r\n"
    )
    rss_before = _rss_bytes(server.proc.pid)  # type: ignore[union-attr]
    request = RawRequest(server.url, head)
    try:
        request.send_until_answered(b"--b\r\n" + b"\0" * MiB, MiB)  # the start of a 1.5 GB body, then no more
        assert request.status() == 401  # the server does not wait for the other 1.4999 GB
        assert "bearer token is required" in request.detail()
        assert b"connection: close" in request.answer.lower()
        assert request.closed.wait(10), "the server keeps the connection open for the rest of the body"
        sent = request.send_until_answered(b"\0" * MiB, 200 * MiB)
    finally:
        request.close()
    assert sent < 200 * MiB  # the closed connection takes no more of the body
    assert _rss_bytes(server.proc.pid) - rss_before < 50 * MiB  # type: ignore[union-attr]


def test_expect_100_continue_with_no_token_never_asks_for_the_body(server: ServerProcess) -> None:
    head = (
        "POST /api/patients HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        f"Content-Length: {200 * MiB}\r\nExpect: 100-continue\r\n\r\n"
    )
    request = RawRequest(server.url, head)
    try:
        assert request.status() == 401  # not "100 Continue"
    finally:
        request.close()


def test_a_bad_token_is_refused_before_the_body_too(server: ServerProcess) -> None:
    head = (
        "POST /api/patients HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer not-a-token\r\n"
        f"Content-Type: application/json\r\nContent-Length: {200 * MiB}\r\n\r\n"
    )
    request = RawRequest(server.url, head)
    try:
        assert request.status() == 401 and "invalid" in request.detail()
    finally:
        request.close()


def test_a_declared_too_large_upload_with_a_token_gets_413_at_once(server: ServerProcess, api: httpx.Client) -> None:
    head = (
        f"POST /api/patients/1/maps HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {_token(api)}\r\n"
        f"Content-Type: multipart/form-data; boundary=b\r\nContent-Length: {300_000_000}\r\n\r\n"
    )
    request = RawRequest(server.url, head)
    try:
        started = time.monotonic()
        assert request.status() == 413  # with no byte of the body sent
        assert time.monotonic() - started < 10
        assert "larger than" in request.detail()
    finally:
        request.close()


def test_a_chunked_json_body_past_the_limit_gets_413_as_it_streams(server: ServerProcess, api: httpx.Client) -> None:
    head = (
        f"POST /api/patients HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {_token(api)}\r\n"
        "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"
    )
    chunk = f"{64 * 1024:x}\r\n".encode() + b" " * (64 * 1024) + b"\r\n"  # 64 KiB of JSON whitespace per chunk
    rss_before = _rss_bytes(server.proc.pid)  # type: ignore[union-attr]
    request = RawRequest(server.url, head)
    try:
        request.sock.sendall(b"1\r\n{\r\n")
        sent = request.send_until_answered(chunk, 200 * MiB)  # a 200 MB JSON body, if nothing stops it
        assert request.status() == 413 and "larger than 1048576 bytes" in request.detail()
    finally:
        request.close()
    assert sent < 100 * MiB  # answered after the first MiB and the socket buffers, not after the whole body
    assert _rss_bytes(server.proc.pid) - rss_before < 50 * MiB  # type: ignore[union-attr]


def test_a_body_within_the_limit_still_works(api: httpx.Client) -> None:
    assert api.post("/api/patients", json={"name": "x" * 100}).status_code == 422  # read and validated as before
    assert api.post("/api/patients", content=b"{" + b" " * (2 * MiB) + b"}",
                    headers={"content-type": "application/json"}).status_code == 413  # fmt: skip
    assert httpx.post(f"{api.base_url}/api/patients", json={}).status_code == 401


def test_a_zip_bomb_upload_gets_422_and_the_server_stays_small(
    api: httpx.Client, server: ServerProcess, patient: dict[str, object], tmp_path: Path
) -> None:
    bomb = write_zip_bomb(tmp_path / "bomb.npz", 1 << 30)  # about 1 MB, 1 GiB when read
    pid = server.proc.pid  # type: ignore[union-attr]
    rss_before = _rss_bytes(pid)
    peak = rss_before
    done = threading.Event()

    def watch() -> None:
        nonlocal peak
        while not done.is_set():
            peak = max(peak, _rss_bytes(pid))
            time.sleep(0.005)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        with open(bomb, "rb") as f:
            r = api.post(f"/api/patients/{patient['id']}/maps", files={"file": ("bomb.npz", f)})
    finally:
        done.set()
        watcher.join()
    assert r.status_code == 422, r.text
    assert "would expand to 1024 MiB" in r.json()["detail"][0]["msg"]
    assert peak - rss_before < 100 * MiB
    assert api.get(f"/api/patients/{patient['id']}/maps").json() == []
