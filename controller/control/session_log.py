"""The MCAP session log, written by the control process's own log writer, every tick.

Channels: the topics of controller.control.messages.CHANNELS as JSON with their pydantic models' JSON schemas
(rounded: controller.control.log_precision), and the 3D scene in Foxglove's protobuf schemas
(controller.control.log_scene); docs/logs.md lists them. Log times are integer
nanoseconds: the session's start (UTC, time.time_ns) plus the backend's clock, so simulated sessions that run
faster than real time keep their own time base. Session metadata (profile, threshold, maps hash, software
version, ...) is an MCAP metadata record "session"; the zone sets in force are attachments.

Writing never blocks the control loop and does not compete with it for Python's GIL: the loop packs each tick
into a short msgpack frame (controller.control.records.pack_tick) and hands it to a pipe in non-blocking mode
(frames the pipe cannot take now wait in a local buffer, retried every tick); a separate writer process
(controller.control.log_writer, spawned at the start of the session) builds the messages, encodes them and writes
zstd-compressed chunks, flushing them to the OS every `flush_interval_s` of log time. When the control process
ends in any way, even killed by SIGKILL, the writer sees the pipe close, writes what it has, the summary and the
footer: the log is complete. If the writer itself is killed (a kill of the whole process group), the file's
complete chunks are all readable (controller.control.log_reader reads files without a footer; `cuffguard log
repair` writes a complete copy); at most the last flush interval is lost. The writer ignores SIGINT and SIGTERM so
that a Ctrl-C or a stop of the group lets the loop end the session.

A log that cannot be written (the writer gone, far behind, or the disk full: log_writer says how it keeps the log
readable) makes `healthy` False and `failure` its reason: the loop enters the safe state with it.
"""

from __future__ import annotations

import contextlib
import fcntl
import multiprocessing
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import msgspec

from controller.control.log_scene import SceneBuilder
from controller.control.log_writer import Builder, writer_main
from controller.control.messages import CHANNELS
from controller.errors import ControllerError

_PACK = msgspec.msgpack.Encoder()
_MAX_PENDING_BYTES = 64 * 1024 * 1024  # the writer is this far behind: the log cannot keep up, stop safely
_F_SETPIPE_SZ = 1031  # Linux fcntl: pipe capacity
RESERVE_BYTES = 8 * 1024 * 1024  # free space kept on the log's disk for closing it and the server's records


class SessionLogError(ControllerError, OSError):
    """The session log cannot be created or written."""


class SessionLog:
    """An open session log. path: the .mcap file to create (it must not exist: a log is never overwritten).

    metadata: str -> str, written as the "session" metadata record. attachments: name -> (media type, bytes).
    builder: turns pack_tick's list into a tick's messages (in the writer process; picklable). scene: the 3D
    scene in Foxglove's schemas (controller.control.log_scene; None: the arm poses as JSON, no scene).
    reserve_bytes: the free space the log leaves on its disk (log_writer: what a full disk does).
    live_port: also serve the session to Foxglove on 127.0.0.1:live_port, from the writer process
    (controller.control.log_live; None, the default: not).
    """

    def __init__(
        self,
        path: str | Path,
        metadata: Mapping[str, str],
        attachments: Mapping[str, tuple[str, bytes]] | None = None,
        start_ns: int | None = None,
        builder: Builder | None = None,
        flush_interval_s: float = 0.25,
        scene: SceneBuilder | None = None,
        reserve_bytes: int = RESERVE_BYTES,
        live_port: int | None = None,
    ) -> None:
        self.path = Path(path)
        self.start_ns = time.time_ns() if start_ns is None else int(start_ns)
        try:
            os.close(os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
        except OSError as exc:
            raise SessionLogError(f"cannot create the session log {self.path}: {exc.strerror}") from exc
        context = multiprocessing.get_context("spawn")
        reader, writer = context.Pipe(duplex=False)
        status_reader, status_writer = context.Pipe(duplex=False)
        self._process = context.Process(
            target=writer_main,
            args=(
                reader,
                status_writer,
                str(self.path),
                dict(metadata),
                dict(attachments or {}),
                builder,
                scene,
                flush_interval_s,
                self.start_ns,
                reserve_bytes,
                live_port,
            ),
            name="cuffguard-session-log",
            daemon=False,
        )
        self._process.start()
        reader.close()
        status_writer.close()
        self._status = status_reader
        self._conn = writer
        self._fd = writer.fileno()
        with contextlib.suppress(OSError):
            fcntl.fcntl(self._fd, _F_SETPIPE_SZ, 1 << 20)
        os.set_blocking(self._fd, False)
        self._pending = bytearray()
        self._error: str | None = None
        self._writer_said = False  # the error came from the writer (alive, writing events only)
        self._reported = False  # `failure` told the loop
        self.dropped = 0  # frames not logged because the writer had failed

    def _send(self, frame: list) -> None:
        if self._error is not None and not (self._writer_said and frame[0] == "w" and frame[1] == "/events"):
            # never raise into the control loop: it sees `healthy` go False and stops safely; a writer that said
            # why (the disk almost full) still takes the session's events (the safe state, the stop)
            self.dropped += 1
            return
        data = _PACK.encode(frame)
        self._pending += len(data).to_bytes(4, "little")
        self._pending += data
        self._drain()

    def _drain(self) -> None:
        while self._pending:
            try:
                n = os.write(self._fd, self._pending)
            except BlockingIOError:
                break
            except OSError as exc:  # the writer is gone
                self._error = self._error or f"the log writer is gone ({exc.strerror})"
                self._writer_said = False
                return
            del self._pending[:n]
        if len(self._pending) > _MAX_PENDING_BYTES:
            self._error = f"the log writer is {len(self._pending)} bytes behind"

    def _t_ns(self, t_s: float) -> int:
        return self.start_ns + round(t_s * 1e9)

    def write(self, topic: str, t_s: float, message: Mapping[str, Any]) -> None:
        """Send a message (a dict of the topic's model fields, plain Python types) at backend time t_s.
        Never raises once the writer has failed (see `healthy`); an unknown topic is a programming error."""
        if topic not in CHANNELS:
            raise SessionLogError(f"unknown topic {topic!r}; topics: {list(CHANNELS)}")
        self._send(["w", topic, self._t_ns(t_s), message])

    def write_tick(self, t_s: float, packed: list) -> None:
        """Send a tick packed by records.pack_tick; the writer builds its messages (needs a builder)."""
        self._send(["t", "", self._t_ns(t_s), packed])

    def add_attachment(self, name: str, media_type: str, data: bytes, t_s: float) -> None:
        """Attach a file (e.g. a zone set swapped in) at backend time t_s."""
        self._send(["a", name, self._t_ns(t_s), [media_type, data]])

    def kick(self) -> None:
        """Hand what is buffered to the pipe (the loop calls this before it waits for the next tick)."""
        self._drain()

    def _poll_status(self) -> None:
        try:
            if self._error is None and self._status.poll():
                self._error = str(self._status.recv())
                self._writer_said = True
        except (OSError, EOFError):
            pass  # the writer is gone: is_alive says so

    @property
    def healthy(self) -> bool:
        """False once the writer has failed, fallen far behind or found the disk full: the control process must
        stop safely (`failure` says why)."""
        self._poll_status()
        return self._error is None and self._process.is_alive()

    @property
    def failure(self) -> str:
        """Why the log is not healthy ("" while it is). Once asked, close() does not raise it again when the log
        was closed complete (the session already ended on it)."""
        self._poll_status()
        self._reported = self._error is not None
        if self._error is None and not self._process.is_alive():
            return f"the log writer ended (status {self._process.exitcode})"
        return self._error or ""

    def close(self) -> None:
        """Send what is buffered, let the writer finish the file (summary, footer), wait for it. Idempotent."""
        if self._conn.closed:
            return
        try:
            if self._pending and (self._error is None or self._writer_said):
                os.set_blocking(self._fd, True)
                with contextlib.suppress(OSError):
                    os.write(self._fd, self._pending)
                    self._pending.clear()
        finally:
            self._conn.close()
            self._process.join(timeout=60)
            self._poll_status()
            self._status.close()
        if self._error is not None and self._process.exitcode == 1:
            raise SessionLogError(f"the session log {self.path} failed: {self._error} (cut back to its last chunk)")
        if self._process.exitcode != 0:
            raise SessionLogError(f"the log writer for {self.path} ended with status {self._process.exitcode}")
        if self._error is not None and not self._reported:
            raise SessionLogError(f"the session log {self.path} failed: {self._error}")

    def __enter__(self) -> SessionLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
