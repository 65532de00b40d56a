"""Session-log size per second at 500 Hz, by encoding and chunk compression, side by side on the same session.

    .venv/bin/python -m bench.log_size [--duration 20] [--scenario exp3]

Runs one simulated session (faster than real time) and keeps every frame the control loop hands its log writer;
then writes the same frames again in memory through the log writer (controller.control.log_writer) once per
variant: the project's topics as JSON at full precision (the log before issue 14), as JSON rounded to the
precision of controller.control.log_precision, or as protobuf (messages made from the topics' pydantic models:
doubles, or floats); with and without the 3D scene in Foxglove's schemas; zstd, lz4 or no chunk compression;
flushed every 0.25 s (the log's setting: at most that much is lost when the writer is killed) or every 1 s.
Prints MB/s of log time, the file's parts (chunks, message indexes, the rest), each topic's share, and the log
writer's work per tick (it must stay well below the tick: its process runs beside the loop).
"""

from __future__ import annotations

import argparse
import copy
import io
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any, get_args, get_origin

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.writer import CompressionType

from controller.control import session
from controller.control.log_scene import SCENE_CHANNELS
from controller.control.log_writer import LogWriter
from controller.control.messages import CHANNELS


class _Recorder(session.SessionLog):
    """The session's log, keeping every frame sent to its writer (in this process)."""

    last: _Recorder | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.frames: list[list[Any]] = []
        self.builder = kwargs.get("builder")
        self.scene = copy.deepcopy(kwargs.get("scene"))
        self.metadata, self.attachments = args[1], args[2]
        _Recorder.last = self
        super().__init__(*args, **kwargs)

    def _send(self, frame: list) -> None:
        self.frames.append(frame)
        super()._send(frame)


class _NullStatus:
    def send(self, _: object) -> None:
        pass


def _proto_classes(double: bool) -> dict[str, Any]:
    """topic -> a protobuf message class with the fields of its pydantic model (repeated for tuples and lists)."""
    fdp = descriptor_pb2.FileDescriptorProto(name="cuffguard_bench.proto", package="cuffguard_bench", syntax="proto3")
    F = descriptor_pb2.FieldDescriptorProto
    real = F.TYPE_DOUBLE if double else F.TYPE_FLOAT

    def add(model: Any) -> str:
        name = model.__name__
        if any(m.name == name for m in fdp.message_type):
            return name
        msg = fdp.message_type.add(name=name)
        for number, (field, info) in enumerate(model.model_fields.items(), start=1):
            ann = info.annotation
            label, kind, type_name = F.LABEL_OPTIONAL, real, ""
            origin = get_origin(ann)
            if origin in (tuple, list):
                label = F.LABEL_REPEATED
                ann = get_args(ann)[0]
            if ann is bool:
                kind = F.TYPE_BOOL
            elif ann is int:
                kind = F.TYPE_INT64
            elif ann is float:
                kind = real
            elif isinstance(ann, type) and hasattr(ann, "model_fields"):
                kind, type_name = F.TYPE_MESSAGE, f".cuffguard_bench.{add(ann)}"
            else:
                kind = F.TYPE_STRING
            added = msg.field.add(name=field, number=number, label=label, type=kind)
            if type_name:
                added.type_name = type_name
        return name

    names = {topic: add(model) for topic, model in CHANNELS.items()}
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    find = pool.FindMessageTypeByName
    return {t: message_factory.GetMessageClass(find(f"cuffguard_bench.{n}")) for t, n in names.items()}


def _proto_encoder(double: bool) -> Any:
    classes = _proto_classes(double)

    def encode_for(topic: str) -> Any:
        cls = classes[topic]

        def encode(message: dict[str, Any]) -> bytes:
            out = cls()
            for k, v in message.items():
                field = getattr(out, k)
                if isinstance(v, list | tuple):
                    if v and isinstance(v[0], dict):
                        for item in v:
                            sub = field.add()
                            for kk, vv in item.items():
                                sub_field = getattr(sub, kk)
                                if isinstance(vv, list | tuple):
                                    sub_field.extend(vv)
                                else:
                                    setattr(sub, kk, vv)
                    else:
                        field.extend(v)
                else:
                    setattr(out, k, v)
            return out.SerializeToString()

        return encode

    return encode_for


def _write(rec: _Recorder, scene: bool, round_json: bool, compression: CompressionType, flush_s: float,
           proto: str = "") -> bytes:  # fmt: skip
    f = io.BytesIO()
    status: Any = _NullStatus()
    log = LogWriter(f, status, rec.builder, copy.deepcopy(rec.scene) if scene else None, flush_s, 0,
                    compression=compression, round_json=round_json)  # fmt: skip
    if proto:
        encoder_for = _proto_encoder(proto == "double")
        encoders = {t: encoder_for(t) for t in CHANNELS}
        # protobuf for the project's topics: wrap add_message to re-encode the JSON it is handed
        add = log.mcap.add_message
        topic_of: dict[int, str] = {}

        def add_message(channel: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
            topic = topic_of.get(channel, "")
            if topic in encoders and (not scene or topic not in SCENE_CHANNELS):
                import msgspec

                data = encoders[topic](msgspec.json.decode(data))
            add(channel, log_time, data, publish_time, sequence)

        log.mcap.add_message = add_message  # type: ignore[method-assign,assignment]
        log.start(rec.metadata, rec.attachments, int(rec.start_ns))
        topic_of.update({cid: t for t, cid in log.channels.items()})
    else:
        log.start(rec.metadata, rec.attachments, int(rec.start_ns))
    for kind, name, t_ns, body in rec.frames:
        log.frame(kind, name, t_ns, body)
    log.finish()
    return f.getvalue()


def _parts(data: bytes) -> tuple[float, dict[str, int], dict[str, int]]:
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    stats = summary.statistics
    duration = (stats.message_end_time - stats.message_start_time) / 1e9
    chunks = sum(c.compressed_size for c in summary.chunk_indexes)
    indexes = sum(c.message_index_length for c in summary.chunk_indexes)
    parts = {"chunks": chunks, "message indexes": indexes, "rest": len(data) - chunks - indexes}
    raw: Counter[str] = Counter()
    for _, channel, message in reader.iter_messages():
        raw[channel.topic] += len(message.data)
    return duration, parts, dict(raw)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.log_size", description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0, help="session length, s (default 20)")
    parser.add_argument("--scenario", default="exp3")
    args = parser.parse_args(argv)
    from app.cli import build_parser
    from app.cli.session import config_from_args

    with tempfile.TemporaryDirectory() as tmp:
        cli = build_parser().parse_args(["session", "run", "--profile", "demo", "--scenario", args.scenario,
                                         "--duration", str(args.duration), "--rate", "500", "--fast",
                                         "--log", str(Path(tmp) / "s.mcap")])  # fmt: skip
        config = config_from_args(cli)
        original = session.SessionLog
        session.SessionLog = _Recorder  # type: ignore[misc]
        try:
            session.run_session(config)
        finally:
            session.SessionLog = original  # type: ignore[misc]
    rec = _Recorder.last
    assert rec is not None
    print(f"== session log size, {args.scenario} {args.duration:g} s at 500 Hz ({len(rec.frames)} frames); "
          "target <= 0.2 MB/s")  # fmt: skip
    Z, L, N = CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE
    variants = [
        ("JSON full precision, no scene (before)", False, False, Z, 0.25, ""),
        ("JSON rounded, no scene", False, True, Z, 0.25, ""),
        ("protobuf doubles, no scene", False, False, Z, 0.25, "double"),
        ("protobuf floats, no scene", False, False, Z, 0.25, "float"),
        ("JSON full precision + scene", True, False, Z, 0.25, ""),
        ("JSON rounded + scene (the log)", True, True, Z, 0.25, ""),
        ("protobuf floats + scene", True, False, Z, 0.25, "float"),
        ("JSON rounded + scene, lz4", True, True, L, 0.25, ""),
        ("JSON rounded + scene, no compression", True, True, N, 0.25, ""),
        ("JSON rounded + scene, flush 0.5 s", True, True, Z, 0.5, ""),
        ("JSON rounded + scene, flush 1 s", True, True, Z, 1.0, ""),
    ]
    print(f"{'variant':42s} {'MB/s':>6s} {'chunks':>7s} {'msg idx':>8s} {'rest':>6s}  (MB/s)")
    shares: dict[str, int] = {}
    ticks = sum(1 for frame in rec.frames if frame[0] == "t")
    for name, scene, round_json, compression, flush_s, proto in variants:
        t0 = time.process_time()  # CPU time: the machine is shared, wall time would count the others' work
        data = _write(rec, scene, round_json, compression, flush_s, proto)
        us = (time.process_time() - t0) / ticks * 1e6
        if name.endswith("(before)"):
            before_us = us
        if name.endswith("(the log)"):
            writer_us = us
        duration, parts, raw = _parts(data)
        mb = {k: v / duration / 1e6 for k, v in parts.items()}
        print(f"{name:42s} {len(data) / duration / 1e6:6.3f} {mb['chunks']:7.3f} {mb['message indexes']:8.3f}"
              f" {mb['rest']:6.3f}")  # fmt: skip
        if name.endswith("(the log)"):
            shares = raw
    print(f"\nthe log writer's CPU time per tick, in this process: {writer_us:.0f} us for the log, {before_us:.0f} us "
          f"before ({writer_us / before_us:.1f}x; a tick is 2000 us at 500 Hz)")  # fmt: skip
    total = sum(shares.values())
    print("\nthe log's topics, uncompressed share (kB/s of log time):")
    for topic, n in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"  {topic:24s} {n / duration / 1e3:8.1f} kB/s  {100 * n / total:5.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
