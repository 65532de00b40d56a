"""Password hashing (argon2) off the event loop and off the shared thread pool: a bounded pool of its own.

argon2id takes ~50 ms of a core and 64 MiB per hash by design. Run in the server's shared thread pool, 40
logins at once took every worker of it, and a session Stop waited behind them (6.9 s). PasswordPool runs the
work on `workers` threads of its own (argon2-cffi releases the GIL while hashing, so the event loop and every
other request go on) and lets at most `max_waiting` more wait; beyond that a login gets 429 at once rather than
a place in an ever longer queue (and the hashes' memory stays bounded: workers x 64 MiB).
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from app.core.errors import TooManyRequests

T = TypeVar("T")


def default_workers() -> int:
    """Half the machine's cores (at least one): hashing never takes every core."""
    return max(1, (os.cpu_count() or 2) // 2)


class PasswordPool:
    """`await pool.run(fn, *args)`: fn on one of `workers` threads; TooManyRequests when `max_waiting` wait."""

    def __init__(self, workers: int | None = None, max_waiting: int = 64) -> None:
        self.workers = workers or default_workers()
        self.max_waiting = max_waiting
        self._executor = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="cuffguard-argon2")
        self._pending = 0  # touched on the event loop only

    async def run(self, fn: Callable[..., T], *args: object) -> T:
        if self._pending >= self.workers + self.max_waiting:
            raise TooManyRequests("too many logins at once; try again in a moment", retry_after_s=1.0)
        self._pending += 1
        try:
            return await asyncio.get_running_loop().run_in_executor(self._executor, fn, *args)
        finally:
            self._pending -= 1

    def shutdown(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)
