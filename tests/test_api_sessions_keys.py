"""The session key file (DATA/sessions/<id>.key) is removed on every way a session ends, here the one without a
watched process: a session the store has as running whose control process is gone when the server starts
(a server killed with -9 mid-session, the session ending before the restart) is reconciled, and its key goes
with it; and a session whose control process cannot be launched leaves none. tests/test_api_sessions_faults.py
runs a server killed mid-session with real server and control processes."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest
from sqlalchemy import select

import app.sessions.supervisor as supervisor_module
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


def test_a_session_whose_process_cannot_be_launched_leaves_no_key(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    context = start(Settings(data_dir=tmp_path, viewer_port=None))
    context.supervisor.start()

    def no_process(*args: object, **kwargs: object) -> None:
        raise OSError(errno.EAGAIN, "no process can be made")

    monkeypatch.setattr(supervisor_module.subprocess, "Popen", no_process)
    try:
        with context.sessions() as db:
            patient_id = db.scalars(select(Patient.id)).first()
            assert patient_id is not None
            row = SessionRecord(patient_id=patient_id, robot="iiwa", status="created", request={}, config={},
                                created_by="clinician")  # fmt: skip
            db.add(row)
            db.commit()
            with pytest.raises(OSError, match="no process can be made"):
                context.supervisor.launch(db, row)
            assert not (tmp_path / "sessions" / f"{row.id}.key").exists()
    finally:
        context.supervisor.stop(timeout_s=1.0)
