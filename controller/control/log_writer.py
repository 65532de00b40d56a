"""The log writer process of a session log (controller.control.session_log): frames from its pipe -> MCAP.

Channels: the project's own topics (controller.control.messages.CHANNELS) as JSON with their pydantic JSON
schemas, rounded to the precision of controller.control.log_precision; the 3D scene (controller.control.log_scene)
as protobuf in Foxglove's well-known schemas. zstd chunks, flushed to the OS every `flush_interval_s` of log time.
A fault in the scene (a drawing) stops only the scene's topics, with a warning event saying why; the session goes on.

A writer behind the loop keeps the log's promise (a kill of the whole process group loses at most the last flush
interval) by dropping the scene's drawings first: on a tick more than `SCENE_MAX_LAG_S` of log time older than the
newest frame the writer has read, a 30 Hz scene frame due (/tf, /scene/arm) is dropped and the strain sphere
waits (log_scene.SceneBuilder.messages' draw). The project's own topics (state, commands, events) and the tick's
arm poses are always written, every tick. The dropped frames are counted in the log: one warning event on
/events per flush interval that dropped any ("the log's 3D scene dropped N frames ...").

Live (off by default): with a `live` server (controller.control.log_live), every message written to the log
also goes, with the same topic, schema and bytes, to foxglove-sdk's WebSocket server in this process, for
Foxglove's app (through the session server's authenticated proxy), except while the writer is behind (the same
SCENE_MAX_LAG_S rule): then the log alone is written, and the live view skips those ticks (`live_skipped`). A live
server that cannot start or publish stops with a warning event saying why; the log and the session go on.

A full disk ends the session in the safe state, never silently (issue 12):
- Before each flush the writer checks the free space of the log's file system. Below `reserve_bytes` (room for
  the summary, the footer, the server's records), it says so to the control process (which enters the safe state
  with that reason), writes only the session's events from then on, and at the end closes the log normally: it is
  complete (summary and footer), readable by every MCAP reader, up to the fault.
- If a write fails all the same (ENOSPC from a disk another program filled, EFBIG past a file-size limit), the
  writer says so, cuts the file back to the end of its last complete chunk (everything before it reads; at most
  the last flush interval is lost), and ends with status 1. `cuffguard log repair FILE` then writes a complete copy.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import signal
import sys
from collections.abc import Callable, Mapping
from multiprocessing.connection import Connection
from typing import Any, BinaryIO

import msgspec
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from controller.control.log_live import ChannelSpec, LiveServer, LiveServerError
from controller.control.log_precision import rounded
from controller.control.log_scene import SCENE_CHANNELS, SceneBuilder
from controller.control.messages import CHANNELS

Builder = Callable[[list], Mapping[str, Mapping[str, Any]]]
CHUNK_BYTES = 1024 * 1024  # uncompressed; a flush closes the chunk earlier (at 500 Hz, ~0.25 s is ~150 kB)
SCENE_MAX_LAG_S = 0.05  # log time the writer may lag its newest frame and still draw the scene (25 ticks at 500 Hz)
SUMMARY_BYTES_PER_CHUNK = 400  # a chunk index in the summary, with its message-index offsets per channel
_ZONES_NAME = re.compile(r"zones-v(\d+)\.json")


class DiskFull(OSError):
    """Less free space than the reserve on the log's file system."""


def _free_bytes(f: BinaryIO) -> int:
    st = os.fstatvfs(f.fileno())
    return st.f_bavail * st.f_frsize


class LogWriter:
    """Writes one log file. `status`: the pipe end to the control process (one str per failure)."""

    def __init__(
        self,
        f: BinaryIO,
        status: Connection,
        builder: Builder | None,
        scene: SceneBuilder | None,
        flush_interval_s: float,
        reserve_bytes: int,
        compression: CompressionType = CompressionType.ZSTD,
        round_json: bool = True,
        live: LiveServer | None = None,
    ) -> None:
        """reserve_bytes <= 0: no free-space check (a file in memory). compression, round_json: what the bench
        compares (bench.log_size); the log uses the defaults. live: the session served to Foxglove too (started
        by `start`, stopped by `finish`)."""
        self.f = f
        self.status = status
        self.builder = builder
        self.scene = scene
        self.scene_topics = set(SCENE_CHANNELS) if scene is not None else set()  # written by the scene, not as JSON
        self.flush_ns = int(flush_interval_s * 1e9)
        self.reserve_bytes = reserve_bytes
        self.mcap = Writer(f, chunk_size=CHUNK_BYTES, compression=compression)
        self.round = rounded if round_json else (lambda topic, message: message)
        self.channels: dict[str, int] = {}
        self.good_offset = 0  # the end of the last complete record handed to the OS
        self.events_only = False  # below the reserve: only the session's events are written
        self.failed = False
        self.last_flush: int | None = None
        self.chunks = 0
        self.encode = msgspec.json.Encoder().encode
        self.threshold: list[float] = []  # per tendon, percent: of the zones in force (on /strain)
        self.newest_ns: int | None = None  # log time of the newest frame read (writer_main sets it per batch)
        self.max_lag_ns = int(SCENE_MAX_LAG_S * 1e9)
        self.scene_frames_dropped = 0  # scene frames (SCENE_HZ) dropped because the writer was behind
        self._dropped_said = 0  # of those, already counted in a warning event
        self.live = live
        self.behind = False  # the frame being written is more than max_lag_ns older than the newest read
        self.live_skipped = 0  # messages not sent live because the writer was behind
        self._live_stopped = True  # stop_live: the live server is stopped (or never ran)

    def start(self, metadata: Mapping[str, str], attachments: Mapping[str, tuple[str, bytes]], start_ns: int) -> None:
        self.mcap.start(profile="", library="cuffguard")
        specs = self.channel_specs()
        schema_ids: dict[str, int] = {}
        for topic, spec in specs.items():
            if spec.schema_name not in schema_ids:
                schema_ids[spec.schema_name] = self.mcap.register_schema(
                    name=spec.schema_name, encoding=spec.schema_encoding, data=spec.schema_data
                )
            self.channels[topic] = self.mcap.register_channel(
                topic, spec.message_encoding, schema_ids[spec.schema_name]
            )
        self.mcap.add_metadata("session", {str(k): str(v) for k, v in metadata.items()})
        for name, (media_type, data) in attachments.items():
            self.mcap.add_attachment(start_ns, start_ns, name, media_type, data)
            if _ZONES_NAME.fullmatch(name):
                self._zones_in_force(data)
        if self.scene is not None:
            try:
                self.scene.prepare()  # the robot model now, before the loop's first tick, not on the hot path
            except Exception as exc:  # a drawing must never end a session: see _scene
                self._scene_failed(start_ns, exc)
        if self.live is not None:
            try:
                self.live.start(specs)
            except Exception as exc:  # the live view must never end a session: see _live_failed
                self._live_failed(start_ns, exc)
        self.flush()

    def channel_specs(self) -> dict[str, ChannelSpec]:
        """topic -> how it is written: the log's channels, and the live server's (the same)."""
        specs: dict[str, ChannelSpec] = {}
        scene_topics = SCENE_CHANNELS if self.scene is not None else {}
        for topic, model in CHANNELS.items():
            if topic in scene_topics:
                continue  # written in Foxglove's schema instead
            schema = json.dumps(model.model_json_schema()).encode()
            specs[topic] = ChannelSpec("json", model.__name__, "jsonschema", schema)
        descriptors: dict[str, bytes] = {}
        for topic, message_class in scene_topics.items():
            name = message_class.DESCRIPTOR.full_name
            if name not in descriptors:  # mcap-protobuf-support's FileDescriptorSet, as its register_schema writes
                descriptors[name] = build_file_descriptor_set(message_class).SerializeToString()
            specs[topic] = ChannelSpec("protobuf", name, "protobuf", descriptors[name])
        return specs

    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        """One message into the log, and to the live server unless the writer is behind (the log goes first)."""
        self.mcap.add_message(self.channels[topic], t_ns, data, t_ns)
        if self.live is not None:
            if self.behind:
                self.live_skipped += 1
                return
            try:
                self.live.publish(topic, t_ns, data)
            except Exception as exc:
                self._live_failed(t_ns, exc)

    def _live_failed(self, t_ns: int, exc: Exception) -> None:
        """The live server stops, said in the log's events; the log and the session go on."""
        self.stop_live()
        reason = str(exc) if isinstance(exc, LiveServerError) else f"the live Foxglove server stopped: {exc!r}"
        print(f"cuffguard: {reason} (the session and its log go on)", file=sys.stderr, flush=True)
        event = {"kind": "warning", "state": "", "reason": reason, "detail": "the session and its log go on"}
        self.mcap.add_message(self.channels["/events"], t_ns, self.encode(event), t_ns)

    def fail(self, reason: str) -> None:
        with contextlib.suppress(OSError):
            self.status.send(reason)

    def flush(self) -> None:
        self.mcap.flush()
        self.chunks += 1
        self.good_offset = self.f.tell()
        if self.events_only or self.reserve_bytes <= 0:
            return
        free = _free_bytes(self.f)
        reserve = self.reserve_bytes + SUMMARY_BYTES_PER_CHUNK * self.chunks
        if free < reserve:
            raise DiskFull(
                errno.ENOSPC,
                f"the disk of the session log is almost full ({free / 1e6:.1f} MB free, {reserve / 1e6:.1f} MB kept "
                "for closing the log)",
            )

    def frame(self, kind: str, name: str, t_ns: int, body: Any) -> None:
        self.behind = self.newest_ns is not None and self.newest_ns - t_ns > self.max_lag_ns
        if self.events_only:
            if kind == "w" and name == "/events":
                self._add(name, t_ns, self.encode(body))
                self.mcap.flush()
                self.good_offset = self.f.tell()
            return
        if kind == "t" and self.builder is not None:
            for topic, message in self.builder(body).items():
                channel = self.channels.get(topic)
                if channel is not None and topic not in self.scene_topics:
                    if topic == "/strain" and self.threshold:
                        message = {**message, "threshold": self.threshold}
                    self._add(topic, t_ns, self.encode(self.round(topic, message)))
            if self.scene is not None:  # behind: the state first, the drawings later (module docstring)
                self._scene(t_ns, body, draw=not self.behind)
        elif kind == "w":
            self._add(name, t_ns, self.encode(self.round(name, body)))
        elif kind == "a":
            self.mcap.add_attachment(t_ns, t_ns, name, body[0], bytes(body[1]))
            match = _ZONES_NAME.fullmatch(name)
            if match:
                zones = self._zones_in_force(bytes(body[1]))
                if zones is not None and self.scene is not None:
                    try:
                        self.scene.set_zones(zones, int(match.group(1)))
                    except Exception as exc:  # a drawing must never end a session: see _scene
                        self._scene_failed(t_ns, exc)
        if self.last_flush is None:
            self.last_flush = t_ns
        elif t_ns - self.last_flush >= self.flush_ns:
            self._say_dropped(t_ns)
            self.flush()
            self.last_flush = t_ns

    def _say_dropped(self, t_ns: int) -> None:
        """The ticks whose scene was dropped since the last such event, as a warning event (before the flush)."""
        n = self.scene_frames_dropped - self._dropped_said
        if n <= 0:
            return
        self._dropped_said = self.scene_frames_dropped
        event = {
            "kind": "warning",
            "state": "",
            "reason": f"the log's 3D scene dropped {n} frames: its writer was behind the loop",
            "detail": f"/tf and /scene/arm frames not drawn where the writer lagged its newest frame by more than "
            f"{SCENE_MAX_LAG_S:g} s; {self.scene_frames_dropped} so far; the session's own topics and the arm "
            "poses are complete",
        }
        self._add("/events", t_ns, self.encode(event))

    def _scene(self, t_ns: int, packed: list, draw: bool) -> None:
        scene = self.scene
        assert scene is not None
        try:
            messages = [(topic, proto.SerializeToString()) for topic, proto in scene.messages(t_ns, packed, draw)]
        except Exception as exc:  # a fault in the 3D scene (a drawing) must not end the session: the rest goes on
            self._scene_failed(t_ns, exc)
            return
        self.scene_frames_dropped = scene.frames_dropped
        for topic, data in messages:
            self._add(topic, t_ns, data)

    def _scene_failed(self, t_ns: int, exc: Exception) -> None:
        """The scene stops (its topics end here), said in the log's events; the session's own topics go on."""
        self.scene = None
        event = {"kind": "warning", "state": "", "reason": f"the log's 3D scene stopped: {exc!r}", "detail": ""}
        self._add("/events", t_ns, self.encode(event))

    def _zones_in_force(self, data: bytes) -> dict[str, Any] | None:
        """A zone set's JSON: its threshold per tendon becomes /strain's `threshold`."""
        try:
            zones = json.loads(data)
            threshold, tendons = zones["threshold"], zones["tendons"]
            if isinstance(threshold, dict):
                self.threshold = [float(threshold[t]) for t in tendons]
            else:
                self.threshold = [float(threshold)] * len(tendons)
        except (ValueError, KeyError, TypeError):
            return None
        return dict(zones)

    def finish(self) -> None:
        """The log closed (summary, footer), then the live server stopped."""
        if not self.events_only and self.last_flush is not None:
            self._say_dropped(self.last_flush)
        self.mcap.finish()
        self.f.flush()
        self.stop_live()

    def stop_live(self) -> bool:
        """The live server stopped (its clients disconnected); the log is not affected. Idempotent. False if it
        had not stopped within log_live.STOP_S (a client that does not read)."""
        live, self.live = self.live, None
        if live is not None:
            try:
                self._live_stopped = live.stop()
            except Exception:
                self._live_stopped = False
        return self._live_stopped


def writer_main(
    reader: Connection,
    status: Connection,
    path: str,
    metadata: dict[str, str],
    attachments: dict[str, tuple[str, bytes]],
    builder: Builder | None,
    scene: SceneBuilder | None,
    flush_interval_s: float,
    start_ns: int,
    reserve_bytes: int,
    live_port: int | None = None,
) -> None:
    """The log writer process: frames from the pipe -> MCAP records, until the pipe closes. live_port: serve
    the session to Foxglove on 127.0.0.1:live_port too (controller.control.log_live; None: not)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # past a file-size limit: EFBIG, handled, rather than a kill
    unpack = msgspec.msgpack.Decoder()
    f = open(path, "wb")
    live = LiveServer(live_port) if live_port is not None else None
    log = LogWriter(f, status, builder, scene, flush_interval_s, reserve_bytes, live=live)
    fd = reader.fileno()
    try:
        log.start(metadata, attachments, start_ns)
    except OSError as exc:
        log.failed = True
        log.fail(f"the session log cannot be written: {exc.strerror or exc}")
    buffer = bytearray()
    while True:
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            break  # the control process closed the pipe, or ended
        if log.failed:
            continue  # keep reading, so the control process is never blocked; nothing more is written
        buffer += chunk
        offset = 0
        frames = []  # every complete frame read: the newest one's time tells how far behind the writer is
        while len(buffer) - offset >= 4:
            size = int.from_bytes(buffer[offset : offset + 4], "little")
            if len(buffer) - offset - 4 < size:
                break
            frames.append(unpack.decode(buffer[offset + 4 : offset + 4 + size]))
            offset += 4 + size
        del buffer[:offset]
        if frames:
            log.newest_ns = frames[-1][2]
        try:
            for kind, name, t_ns, body in frames:
                try:
                    log.frame(kind, name, t_ns, body)
                except DiskFull as exc:
                    log.events_only = True
                    log.fail(str(exc.strerror))
        except OSError as exc:
            log.failed = True
            log.fail(f"the session log cannot be written: {exc.strerror or exc}")
    if not log.failed:
        try:
            log.finish()
        except OSError as exc:
            log.failed = True
            log.fail(f"the session log cannot be closed: {exc.strerror or exc}")
    with contextlib.suppress(OSError):
        f.close()
    if log.failed:
        with contextlib.suppress(OSError):
            os.truncate(path, log.good_offset)  # back to the last complete chunk: every record before it reads
    if not log.stop_live():
        # a live client that does not read holds the server's stop (and foxglove-sdk's exit handler): the log is
        # closed, so end now rather than make the session wait for that client
        os._exit(1 if log.failed else 0)
    if log.failed:
        raise SystemExit(1)
