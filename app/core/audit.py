"""The audit trail of security events: one JSON object per line in DATA/audit.jsonl (created 0600, appended,
fsynced), each also printed to the server's output. Events: an account locked after failed logins, a lockout
lifted (by whom). Each line: {"at": UTC ISO time, "event": ..., and the event's fields}."""

from __future__ import annotations

import json
import os
import threading
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

AUDIT_FILE = "audit.jsonl"
_lock = threading.Lock()


def audit(data_dir: Path, event: str, **fields: Any) -> dict[str, Any]:
    """Append the event to DATA/audit.jsonl and print it; the record written."""
    record = {"at": datetime.now(UTC).isoformat(), "event": event, **fields}
    line = json.dumps(record, ensure_ascii=True)
    with _lock:
        fd = os.open(data_dir / AUDIT_FILE, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
        try:
            os.write(fd, (line + "\n").encode())
            os.fsync(fd)
        finally:
            os.close(fd)
    print(f"cuffguard: audit: {line}", flush=True)
    return record


def read_audit(data_dir: Path) -> list[dict[str, Any]]:
    path = data_dir / AUDIT_FILE
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
