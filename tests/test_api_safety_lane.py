"""Pause, resume, stop and a running session's new threshold never wait for a worker of the shared thread pool
(where logins, the store and every `def` route run): the app in this process, with that pool's only worker held,
still answers them. And the password pool runs at most its workers' hashes at once, refusing (429) beyond its
queue."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable, Coroutine
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, TypeVar

import anyio.to_thread
import httpx
import pytest
from pydantic import SecretStr

from app.core.config import Settings
from app.core.errors import TooManyRequests
from app.core.password_pool import PasswordPool
from app.main import create_app

PASSWORD = "lane-test-password-1"
T = TypeVar("T")


def _in_a_thread(make: Callable[[], Coroutine[Any, Any, T]]) -> T:
    """asyncio.run in a thread of its own (the browser tests leave an event loop in the main thread)."""
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(lambda: asyncio.run(make())).result()


async def _held_shared_pool(tmp: Path) -> dict[str, int]:
    settings = Settings(data_dir=tmp / "data", admin_password=SecretStr(PASSWORD), viewer_port=None)
    app = create_app(settings)
    codes: dict[str, int] = {}
    async with app.router.lifespan_context(app):
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://lane") as client:
            login = await client.post("/api/auth/token", data={"username": "clinician", "password": PASSWORD})
            headers = {"Authorization": f"Bearer {login.json()['access_token']}"}
            limiter = anyio.to_thread.current_default_thread_limiter()
            tokens = limiter.total_tokens
            release = threading.Event()
            limiter.total_tokens = 1
            holder = asyncio.ensure_future(anyio.to_thread.run_sync(release.wait))  # the pool's only worker
            await asyncio.sleep(0.1)
            try:
                for name in ("pause", "resume", "stop"):  # no such session: the lane's own checks answer 404
                    answer = await asyncio.wait_for(client.post(f"/api/sessions/999/{name}", headers=headers), 30)
                    codes[name] = answer.status_code
                threshold = await asyncio.wait_for(
                    client.put("/api/sessions/999/threshold", headers=headers, json={"overall_percent": 2.0}), 30
                )
                codes["threshold"] = threshold.status_code
                no_token = await asyncio.wait_for(client.post("/api/sessions/999/stop"), 30)
                codes["no token"] = no_token.status_code
                for body in ({"overall_percent": 2.0}, {"overall_percent": "lots"}, {}):  # 401 before any 422
                    anonymous = await asyncio.wait_for(client.put("/api/sessions/999/threshold", json=body), 30)
                    codes[f"no token, threshold {body}"] = anonymous.status_code
            finally:
                release.set()
                await holder
                limiter.total_tokens = tokens
            codes["held"] = 1
    return codes


def test_the_session_commands_are_answered_with_the_shared_pool_held(tmp_path: Path) -> None:
    codes = _in_a_thread(lambda: _held_shared_pool(tmp_path))
    assert codes == {
        "pause": 404,
        "resume": 404,
        "stop": 404,
        "threshold": 404,
        "no token": 401,
        "no token, threshold {'overall_percent': 2.0}": 401,
        "no token, threshold {'overall_percent': 'lots'}": 401,
        "no token, threshold {}": 401,
        "held": 1,
    }


def test_the_password_pool_bounds_concurrent_hashes_and_its_queue() -> None:
    pool = PasswordPool(workers=2, max_waiting=3)
    running = peak = 0
    lock = threading.Lock()

    def work() -> None:
        nonlocal running, peak
        with lock:
            running += 1
            peak = max(peak, running)
        time.sleep(0.05)
        with lock:
            running -= 1

    async def many() -> list[object]:
        return await asyncio.gather(*(pool.run(work) for _ in range(8)), return_exceptions=True)

    try:
        results = _in_a_thread(many)
    finally:
        pool.shutdown()
    refused = [r for r in results if isinstance(r, TooManyRequests)]
    assert peak == 2  # never more hashes at once than workers
    assert len(refused) == 8 - 2 - 3 and all(r.retry_after_s >= 1 for r in refused)  # the rest: 429 at once


@pytest.mark.parametrize("cores", [1, 2, 8])
def test_the_default_pool_leaves_cores_free(cores: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("os.cpu_count", lambda: cores)
    assert PasswordPool().workers == max(1, cores // 2)
