"""Reading a session log for analysis: its topics, each as numpy arrays (or a pandas DataFrame), its config and
zone sets. Reads every version of the log (the JSON-only logs before issue 14, and the logs with the Foxglove
scene) and logs cut short (a killed writer, a full disk): up to their last complete chunk.

    from controller.logs import open_log
    log = open_log("session.mcap")
    log.topics                          # {"/joint_state": TopicInfo(...), ...}
    q = log.table("/joint_state")["q"]  # (n, 7) rad; every table has "t_s", seconds since the session's start
    df = log.dataframe("/strain")       # pandas, one column per number ("tendons_0", ...), if pandas is installed
    log.config["threshold"], log.zones[0].zones
"""

from __future__ import annotations

import json
import re
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import msgspec
import numpy as np
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from controller.errors import ControllerError

_JSON = msgspec.json.Decoder()
_ZONES_NAME = re.compile(r"zones-v(\d+)\.json")


class LogReadError(ControllerError, ValueError):
    """The file is not a readable cuffguard session log."""


class LogCutBeforeChunkError(LogReadError):
    """An MCAP log cut short before its first complete chunk (a writer killed in its first second): it has a
    header and maybe its metadata and attachments, but no channel and no message, so nothing can recover it."""


_MCAP_MAGIC = b"\x89MCAP0\r\n"


def unreadable(path: Path, exc: Exception, what: str) -> LogReadError:
    """The error for a file whose records could not be read before any channel (`exc`, from the MCAP stream
    reader), saying what is wrong with it: empty, not MCAP, or cut before its first complete chunk."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            start = f.read(len(_MCAP_MAGIC))
    except OSError as exc2:
        return LogReadError(f"cannot read {path}: {exc2.strerror}")
    if size == 0:
        return LogReadError(f"{path} is empty, not {what}")
    if not _MCAP_MAGIC.startswith(start):
        return LogReadError(f"{path} is not {what}: it does not start with the MCAP magic")
    if isinstance(exc, (EndOfFile, EOFError, struct.error)):  # the stream ended inside a record
        return LogCutBeforeChunkError(
            f"{path} is cut short ({size} bytes) before its first complete chunk: no channel and no message to read"
        )
    return LogReadError(f"{path} is not {what}: {exc or type(exc).__name__}")


class TopicInfo(NamedTuple):
    """A topic of the log: its message encoding ("json", "protobuf"), schema name and message count."""

    encoding: str
    schema: str
    messages: int


class ZoneSetAt(NamedTuple):
    """A zone set in force from t_s (seconds since the session's start), version `version`."""

    t_s: float
    version: int
    zones: Any  # controller.zones.ZoneSet


def _protobuf_decoder(schema: Schema) -> Callable[[bytes], Any]:
    from mcap_protobuf.decoder import DecoderFactory

    decoder = DecoderFactory().decoder_for("protobuf", schema)
    if decoder is None:
        raise LogReadError(f"cannot decode the protobuf schema {schema.name!r}")
    return decoder


def protobuf_to_dict(message: Any) -> dict[str, Any]:
    """A protobuf message as a dict (field names as in the schema, every field present, 64-bit ints as ints)."""
    from google.protobuf.json_format import MessageToDict

    return MessageToDict(message, preserving_proto_field_name=True, always_print_fields_with_no_presence=True)


def pose_in_frame_as_pose(message: Any) -> dict[str, Any]:
    """A foxglove.PoseInFrame as the JSON Pose of the logs before issue 14 (position m, orientation [x, y, z, w])."""
    p, o = message.pose.position, message.pose.orientation
    return {"frame_id": message.frame_id, "position": [p.x, p.y, p.z], "orientation": [o.x, o.y, o.z, o.w]}


@dataclass
class _Channel:
    topic: str
    encoding: str
    schema: Schema | None
    messages: list[tuple[int, bytes]] = field(default_factory=list)
    _decoder: Callable[[bytes], Any] | None = None

    @property
    def schema_name(self) -> str:
        return self.schema.name if self.schema is not None else ""

    def decode(self, data: bytes) -> Any:
        if self.encoding == "json":
            return _JSON.decode(data)
        if self.encoding == "protobuf" and self.schema is not None:
            if self._decoder is None:
                self._decoder = _protobuf_decoder(self.schema)
            return self._decoder(data)
        raise LogReadError(f"topic {self.topic}: message encoding {self.encoding!r} is not readable")


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    elif isinstance(value, list) and value and isinstance(value[0], dict):
        for i, v in enumerate(value):
            _flatten(f"{prefix}[{i}]", v, out)
    else:
        out[prefix] = value


class SessionLogFile:
    """A session log read into memory (messages decoded when a topic is asked for). `complete`: the file has its
    footer (False for a log cut short: read up to its last complete chunk)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.complete = False
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, tuple[int, str, bytes]] = {}  # name -> (log time ns, media type, data)
        self._channels: dict[int, _Channel] = {}
        self._schemas: dict[int, Schema] = {}
        try:
            with open(self.path, "rb") as f:
                self._read(f)
        except OSError as exc:
            raise LogReadError(f"cannot read {self.path}: {exc.strerror}") from exc
        if "session" not in self.metadata:
            raise LogReadError(f"{self.path} has no cuffguard session metadata (not a cuffguard session log?)")

    def _read(self, f: Any) -> None:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    self._schemas[record.id] = record
                elif isinstance(record, Channel) and record.id not in self._channels:  # (repeated in the summary)
                    schema = self._schemas.get(record.schema_id)
                    self._channels[record.id] = _Channel(record.topic, record.message_encoding, schema)
                elif isinstance(record, Message):
                    channel = self._channels.get(record.channel_id)
                    if channel is not None:
                        channel.messages.append((record.log_time, bytes(record.data)))
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Attachment):
                    self.attachments[record.name] = (record.log_time, record.media_type, bytes(record.data))
                elif isinstance(record, Footer):
                    self.complete = True
        except (McapError, EOFError, ValueError, struct.error) as exc:
            if not self._channels:
                raise unreadable(self.path, exc, "an MCAP session log") from exc
            self.complete = False  # a torn last record: keep what came before it

    # what the log holds ---------------------------------------------------------------------------------------
    @property
    def start_ns(self) -> int:
        """The session's start (UTC ns): log times are this plus the backend's clock."""
        return int(self.metadata.get("session", {}).get("start_ns", "0"))

    @property
    def session(self) -> dict[str, str]:
        """The "session" metadata: profile, scenario, mode, threshold, maps hash, software version, ..."""
        return dict(self.metadata.get("session", {}))

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """topic -> TopicInfo, in the order the log declares them."""
        out = {}
        for c in self._channels.values():
            out[c.topic] = TopicInfo(c.encoding, c.schema_name, len(c.messages))
        return out

    @property
    def config(self) -> dict[str, Any]:
        """The SessionConfig the session ran with, as its JSON dict (controller.control.config.SessionConfig
        .model_validate(log.config) for the model)."""
        entry = self.attachments.get("config.json")
        if entry is None:
            raise LogReadError(f"{self.path} has no config.json attachment")
        return dict(json.loads(entry[2]))

    @property
    def zones(self) -> list[ZoneSetAt]:
        """The zone sets in force, by version: the first from the start, each later one from its swap."""
        from controller.zones import ZoneSet

        found = []
        for name, (t_ns, _, data) in self.attachments.items():
            match = _ZONES_NAME.fullmatch(name)
            if match:
                t_s = max(t_ns - self.start_ns, 0) / 1e9
                found.append(ZoneSetAt(t_s, int(match.group(1)), ZoneSet.from_json(data.decode())))
        return sorted(found, key=lambda z: z.version)

    def _channel(self, topic: str) -> _Channel:
        for c in self._channels.values():
            if c.topic == topic:
                return c
        raise LogReadError(f"{self.path} has no topic {topic!r}; topics: {list(self.topics)}")

    def messages(self, topic: str) -> Iterator[tuple[int, Any]]:
        """(log time ns, message) of a topic in file order: a dict (JSON) or the protobuf message."""
        channel = self._channel(topic)
        for t_ns, data in channel.messages:
            yield t_ns, channel.decode(data)

    def dicts(self, topic: str) -> list[tuple[int, dict[str, Any]]]:
        """(log time ns, message as a dict) of a topic: protobuf messages converted (protobuf_to_dict), the arm poses
        (foxglove.PoseInFrame) in the JSON Pose form of the older logs, so that both read alike."""
        pose = self._channel(topic).schema_name == "foxglove.PoseInFrame"
        out = []
        for t_ns, m in self.messages(topic):
            if not isinstance(m, dict):
                m = pose_in_frame_as_pose(m) if pose else protobuf_to_dict(m)
            out.append((t_ns, m))
        return out

    def table(self, topic: str) -> dict[str, np.ndarray]:
        """A topic as numpy arrays: "t_s" (n,) seconds since the session's start, and one array per field, nested
        fields named with dots and indices ("maps[0].weight", "pose.position.x"); a vector field (n, k); numbers
        as float (bool and int fields keep their kind), text as str. Units: controller.control.messages."""
        rows = self.dicts(topic)
        t = np.array([t_ns for t_ns, _ in rows], dtype=np.int64)
        out: dict[str, np.ndarray] = {"t_s": (t - self.start_ns) / 1e9}
        flat_rows = []
        for _, m in rows:
            flat: dict[str, Any] = {}
            _flatten("", m, flat)
            flat_rows.append(flat)
        names: list[str] = []
        for flat in flat_rows:
            names.extend(k for k in flat if k not in names)
        for name in names:
            values = [flat.get(name) for flat in flat_rows]
            out[name] = _column(values)
        return out

    def dataframe(self, topic: str) -> Any:
        """A topic as a pandas DataFrame (pandas must be installed): one column per number, a vector field split
        into name_0, name_1, ...; "t_s" first."""
        try:
            import pandas as pd
        except ImportError as exc:
            raise LogReadError("dataframe() needs pandas (pip install pandas); table() gives numpy arrays") from exc
        return pd.DataFrame(columns_of(self.table(topic)))


def _column(values: list[Any]) -> np.ndarray:
    present = [v for v in values if v is not None]
    sample = present[0] if present else None
    if isinstance(sample, bool):
        return np.array([bool(v) for v in values])
    if isinstance(sample, int) and all(isinstance(v, int) for v in present):
        return np.array([0 if v is None else v for v in values], dtype=np.int64)
    if isinstance(sample, int | float):
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    if isinstance(sample, list) and all(isinstance(v, list) and len(v) == len(sample) for v in present):
        width = len(sample)
        return np.array([[np.nan] * width if v is None else v for v in values], dtype=float).reshape(-1, width)
    return np.array(["" if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in values], dtype=str)


def columns_of(table: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A table's arrays as 1-D columns: a (n, k) array becomes name_0 ... name_{k-1}."""
    out: dict[str, np.ndarray] = {}
    for name, values in table.items():
        if values.ndim == 2:
            for k in range(values.shape[1]):
                out[f"{name}_{k}"] = values[:, k]
        else:
            out[name] = values
    return out


def open_log(path: str | Path) -> SessionLogFile:
    """Open a session log (complete or cut short). Raises LogReadError for a missing or foreign file."""
    return SessionLogFile(path)
