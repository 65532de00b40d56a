"""Session logs (MCAP) for researchers: open one, list its topics, get a topic as numpy arrays or a pandas
DataFrame, the session's config and zone sets (`open_log`, reader); every topic as CSV (`export_csv`); a
complete copy of a log cut short (`repair_log`). The log's format: docs/control.md, "Session log"."""

from controller.logs.export import csv_name, export_csv
from controller.logs.reader import (
    LogCutBeforeChunkError,
    LogReadError,
    SessionLogFile,
    TopicInfo,
    ZoneSetAt,
    columns_of,
    open_log,
    pose_in_frame_as_pose,
    protobuf_to_dict,
)
from controller.logs.repair import Repaired, repair_log

__all__ = [
    "LogCutBeforeChunkError",
    "LogReadError",
    "Repaired",
    "SessionLogFile",
    "TopicInfo",
    "ZoneSetAt",
    "columns_of",
    "csv_name",
    "export_csv",
    "open_log",
    "pose_in_frame_as_pose",
    "protobuf_to_dict",
    "repair_log",
]
