"""`repair_log`: a complete copy (summary, footer) of a session log cut short, from its complete records.

A log whose writer was killed, or whose disk filled, ends without its summary and footer, maybe in a torn chunk:
the stream readers (controller.logs.open_log, the server's summary) read it up to there, but a reader that seeks
(mcap's make_reader, Foxglove) needs the summary. The copy has every schema, channel, message, attachment and
metadata record before the tear, in the same order, in zstd chunks.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import NamedTuple

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from controller.logs.reader import unreadable


class Repaired(NamedTuple):
    """What the copy holds: messages, attachments, and whether the original was complete already."""

    out: Path
    messages: int
    attachments: int
    was_complete: bool


def repair_log(path: str | Path, out: str | Path) -> Repaired:
    """Write a complete copy of the log at `path` to `out` (which must not exist). Raises LogReadError when
    `path` has no readable record, OSError when `out` cannot be written."""
    path, out = Path(path), Path(out)
    fd = os.open(out, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)  # a log is never overwritten
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    pending: dict[int, Channel] = {}
    messages = attachments = 0
    complete = False
    try:
        with open(path, "rb") as src, os.fdopen(fd, "wb") as dst:
            writer = Writer(dst, chunk_size=1024 * 1024, compression=CompressionType.ZSTD)
            writer.start(profile="", library="cuffguard repair")
            try:
                for record in StreamReader(src).records:
                    if isinstance(record, Schema) and record.id not in schemas:
                        schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                    elif isinstance(record, Channel) and record.id not in channels:
                        if record.schema_id and record.schema_id not in schemas:
                            pending[record.id] = record
                            continue
                        channels[record.id] = writer.register_channel(
                            record.topic, record.message_encoding, schemas.get(record.schema_id, 0), record.metadata
                        )
                    elif isinstance(record, Message) and record.channel_id in channels:
                        writer.add_message(
                            channels[record.channel_id], record.log_time, record.data, record.publish_time,
                            record.sequence,
                        )  # fmt: skip
                        messages += 1
                    elif isinstance(record, Attachment):
                        writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                              record.data)  # fmt: skip
                        attachments += 1
                    elif isinstance(record, Metadata):
                        writer.add_metadata(record.name, dict(record.metadata))
                    elif isinstance(record, Footer):
                        complete = True
            except (McapError, EOFError, ValueError, struct.error) as exc:
                if not schemas and not channels:
                    raise unreadable(path, exc, "an MCAP log") from exc
            writer.finish()
    except BaseException:
        out.unlink(missing_ok=True)
        raise
    return Repaired(out, messages, attachments, complete)
