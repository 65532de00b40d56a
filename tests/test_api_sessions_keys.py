"""The session key file (DATA/sessions/<id>.key) is removed on every way a session ends, here the one without a
watched process: a session the store has as running whose control process is gone when the server starts
(a server killed with -9 mid-session, the session ending before the restart) is reconciled, and its key goes
with it. tests/test_api_sessions_faults.py runs the same with real server and control processes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from sqlalchemy import select

from app.core.config import Settings
from app.main import start
from app.store.tables import Patient, SessionRecord


def a_gone_pid() -> int:
    """The PID of a process that has ended (and been reaped): no control process runs under it."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_session_reconciled_at_the_start_loses_its_key(tmp_path: Path) -> None:
    context = start(Settings(data_dir=tmp_path, viewer_port=None))
    sessions = tmp_path / "sessions"
    with context.sessions() as db:
        patient_id = db.scalars(select(Patient.id)).first()
        assert patient_id is not None  # the demo patient of the first start
        row = SessionRecord(patient_id=patient_id, robot="iiwa", status="running", request={}, config={},
                            pid=a_gone_pid(), command_port=40000, created_by="clinician")  # fmt: skip
        db.add(row)
        db.commit()
        sid = row.id
    key = sessions / f"{sid}.key"
    fd = os.open(key, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)  # as the launch left it
    os.write(fd, b"00" * 32)
    os.close(fd)
    try:
        assert context.supervisor.start() == [sid]
    finally:
        context.supervisor.stop(timeout_s=1.0)
    with context.sessions() as db:
        ended = db.get(SessionRecord, sid)
        assert ended is not None
        assert ended.status not in ("running", "paused", "stopping"), ended.status  # reconciled: ended
    assert not key.exists()
