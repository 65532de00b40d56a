"""`export_csv`: every topic of a session log as a CSV file, for spreadsheets and MATLAB.

One file per topic (its name with "/" as "_": /joint_state -> joint_state.csv), one row per message, the first
column t_s (seconds since the session's start), then one column per number (a vector field as name_0, name_1,
...); units are those of controller.control.messages. Also session.json (the session metadata and config) and
the zone sets (zones-vN.json).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from controller.logs.reader import SessionLogFile, columns_of


def csv_name(topic: str) -> str:
    """The CSV file of a topic: /shoulder/angles -> shoulder_angles.csv."""
    return topic.strip("/").replace("/", "_") + ".csv"


def export_csv(log: SessionLogFile, out_dir: str | Path) -> list[Path]:
    """Write the log's topics to out_dir (created); returns the files written. Numbers are written in full
    (repr); booleans as 0 and 1."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for topic, info in log.topics.items():
        if info.messages == 0 or topic.startswith("/scene/"):
            continue  # the scene's meshes are for Foxglove, not for a table
        columns = columns_of(log.table(topic))
        path = out_dir / csv_name(topic)
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(list(columns))
            arrays = [c.astype(int) if c.dtype == bool else c for c in columns.values()]
            for row in zip(*arrays, strict=True):
                writer.writerow([repr(float(v)) if isinstance(v, np.floating) else v for v in row])
        written.append(path)
    session = {"metadata": log.session, "complete": log.complete}
    try:
        session["config"] = log.config
    except ValueError:
        pass
    (out_dir / "session.json").write_text(json.dumps(session, indent=2), encoding="utf-8")
    written.append(out_dir / "session.json")
    for name, (_, _, data) in log.attachments.items():
        if name.startswith("zones-v"):
            (out_dir / name).write_bytes(data)
            written.append(out_dir / name)
    return written
