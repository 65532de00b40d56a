"""One installer at a time in a folder of .cache/: the tests install npm packages there at test time (axe-core,
Foxglove's MCAP reader, uPlot where setup did not), and under pytest-xdist two workers can reach the same
install at once: two `npm install`s into one prefix can leave it half written for both.

`cache_lock(folder)` holds an exclusive flock on `folder`.lock beside it for the block: the second worker waits,
then finds the first one's install (each caller checks again inside the block). The lock is released when the
block ends or its process dies, so a killed run leaves no stale lock behind.
"""

from __future__ import annotations

import fcntl
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def cache_lock(folder: Path) -> Iterator[None]:
    """Exclusive, across processes, for the block: `folder`.lock (created with its parent folder)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    with open(folder.with_name(folder.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # waits while another process holds it
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
