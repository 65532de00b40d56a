"""Atomic file writes: a crash or an error leaves the old file or the complete new one, never part of one."""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], object]) -> None:
    """Write a file via write(f) so that path holds either its old content or the complete new one.

    The data goes to a temp file in the same directory, is flushed and fsynced, then os.replace()d over
    path. On any error the temp file is removed, path is untouched, and the error propagates. A new file
    gets mode 0o644; an existing file keeps its mode.
    """
    path = Path(path)
    if not path.parent.is_dir():  # else the error would name the temp file, a name the caller never gave
        raise FileNotFoundError(errno.ENOENT, f"cannot write {path}: the folder {path.parent} does not exist")
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):  # make the rename itself durable (POSIX; not possible everywhere)
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
