"""A full disk ends the session in the safe state with its reason, and the log stays readable (issue 12, 4).

- On a small tmpfs (mounted here when the tests run as root and may mount; skipped otherwise): the log's disk
  fills while the session runs; the writer finds less free space than its reserve, the session enters the safe
  state saying so, and the log is closed complete (make_reader opens it, its events end with the safe state and
  the stop). Once for a control process on its own, once through the server (its database on the same disk):
  the API shows the safe state and its reason, a stop gets an answer (not a 500), the log downloads complete.
- Past a file-size limit (RLIMIT_FSIZE: EFBIG, the same write path as ENOSPC when a disk fills faster than the
  reserve check): the session enters the safe state, the log is cut back to its last complete chunk and reads up
  to there, and `cuffguard log repair` writes a copy that make_reader opens.
"""

from __future__ import annotations

import io
import os
import resource
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from mcap.reader import make_reader

from controller.control.session_log import RESERVE_BYTES
from controller.logs import open_log

REPO = Path(__file__).resolve().parents[1]
RUN = [sys.executable, "-m", "app.cli", "session", "run", "--profile", "demo", "--scenario", "exp3",
       "--duration", "120", "--rate", "500", "--fast", "--quiet"]  # fmt: skip


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 24 MB tmpfs, owner-only; skips where mounting is not permitted."""
    mount = tmp_path / f"disk-{uuid.uuid4().hex[:8]}"
    mount.mkdir(mode=0o700)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m,mode=0700", "tmpfs", str(mount)],
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip() or done.returncode}): the RLIMIT_FSIZE test runs")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def fill(disk: Path, leave_bytes: int) -> None:
    """Fill the disk with a file until `leave_bytes` are free."""
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with open(disk / "filler", "wb") as f:
        f.write(b"\0" * max(free - leave_bytes, 0))


def events(path: Path) -> list[dict]:
    return [m for _, m in open_log(path).dicts("/events")]


def test_a_full_disk_puts_the_session_in_the_safe_state_and_closes_the_log_complete(small_disk: Path) -> None:
    fill(small_disk, RESERVE_BYTES + 1_500_000)  # ~1.5 MB of log: about 7 s of the session
    log = small_disk / "s.mcap"
    done = subprocess.run([*RUN, "--log", str(log)], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 3, done.stdout + done.stderr  # the safe state
    assert "almost full" in done.stdout and "SAFE STATE" in done.stdout
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()  # complete: summary and footer
    assert summary is not None and summary.statistics is not None and summary.statistics.message_count > 10_000
    kinds = [(e["kind"], e["reason"]) for e in events(log)]
    assert any(k == "safe_state" and "almost full" in r for k, r in kinds), kinds
    assert kinds[-1][0] == "stop"  # the events after the fault are in it


def test_a_file_size_limit_cuts_the_log_back_to_its_last_chunk_and_repair_completes_it(tmp_path: Path) -> None:
    log = tmp_path / "s.mcap"
    limit = 1_500_000

    def limited() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    done = subprocess.run([*RUN, "--log", str(log)], cwd=REPO, capture_output=True, text=True, timeout=300,
                          preexec_fn=limited)  # fmt: skip
    assert done.returncode == 3, done.stdout + done.stderr
    assert "File too large" in done.stdout and "SAFE STATE" in done.stdout
    assert log.stat().st_size <= limit
    kept = open_log(log)  # reads up to the last complete chunk, without an error
    assert not kept.complete and kept.topics["/safety"].messages > 2000
    repaired = tmp_path / "repaired.mcap"
    fixed = subprocess.run([sys.executable, "-m", "app.cli", "log", "repair", str(log), "--out", str(repaired)],
                           cwd=REPO, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert fixed.returncode == 0, fixed.stderr
    with open(repaired, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == sum(info.messages for info in kept.topics.values())


def test_a_full_disk_under_the_server_shows_the_safe_state_and_its_reason(small_disk: Path) -> None:
    from api_server import ServerProcess, login
    from test_api_sessions import DEMO, wait_status

    server = ServerProcess(small_disk / "data").start()
    try:
        with login(server.url) as api:
            body = {**DEMO, "realtime": False, "duration_s": 600.0, "rate_hz": 500.0}
            sid = int(api.post("/api/sessions", json=body).json()["id"])
            assert api.post(f"/api/sessions/{sid}/start").status_code == 200
            time.sleep(1.0)
            fill(small_disk, RESERVE_BYTES + 1_000_000)
            row = wait_status(api, sid, ("finished", "failed", "safe_state"), timeout_s=120.0)
            assert row["status"] == "safe_state", row
            assert "almost full" in row["reason"], row
            stop = api.post(f"/api/sessions/{sid}/stop")
            assert stop.status_code == 409, stop.text  # an answer: it has ended (not a 500)
            log = api.get(f"/api/sessions/{sid}/log")
            assert log.status_code == 200
            summary = make_reader(io.BytesIO(log.content)).get_summary()
            assert summary is not None and summary.statistics is not None
            s = api.get(f"/api/sessions/{sid}/summary").json()
            assert s["complete"] is True and any("almost full" in e for e in s["safe_state_entries"]), s
    finally:
        server.stop()


def test_a_safe_state_whose_outcome_could_not_be_printed_is_recorded_with_the_logs_reason(tmp_path: Path) -> None:
    from app.sessions.outcome import decide

    out, err = tmp_path / "1.out", tmp_path / "1.err"
    out.write_bytes(b"")  # stdout's disk was full: no outcome line
    err.write_bytes(b"")
    summary = {"safe_state_entries": ["session log failed: the disk of the session log is almost full"]}
    assert decide(3, out, err, summary) == ("safe_state", summary["safe_state_entries"][0])
    assert decide(3, out, err, None).status == "safe_state"  # not "failed": exit status 3 is the safe state
