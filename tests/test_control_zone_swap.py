"""ZoneSwapper.take never waits: while the helper process starts (its spawn holds the lock), the loop's tick goes
on (a robot over FRI drops its connection's quality after a few missed answers)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from controller.control.zone_swap import ZoneSwapper
from controller.maps import StrainMapSet

DEMO = Path(__file__).resolve().parents[1] / "profiles" / "demo" / "strainmaps.npz"


@pytest.mark.exclusive_cpu  # "at once" is within 50 ms of time.perf_counter()
def test_take_returns_at_once_while_the_helper_starts() -> None:
    swapper = ZoneSwapper(StrainMapSet.load(DEMO), "mvee")
    held, release = threading.Event(), threading.Event()

    def starting_helper() -> None:  # what _start does while it spawns the helper: hold the lock
        with swapper._lock:
            held.set()
            release.wait(5.0)

    thread = threading.Thread(target=starting_helper)
    thread.start()
    try:
        assert held.wait(5.0)
        t0 = time.perf_counter()
        assert swapper.take() is None
        assert time.perf_counter() - t0 < 0.05
    finally:
        release.set()
        thread.join()
        swapper.close()
    swapper._ready = ("threshold 2", None, "refused", b"")  # a finished request is taken once the lock is free
    assert swapper.take() == ("threshold 2", None, "refused", b"") and swapper.take() is None
