"""JobRunner: runs queued jobs one at a time, each in a worker process (app/jobs/worker.py), and keeps their
state in the store: progress (from the worker's progress.json, every 0.2 s), cancel (SIGTERM to the worker),
and the outcome: the generated file imported as the patient's strain maps (validated like an upload), or the
error. Jobs get DATA/jobs/<id>/ as their folder; it is removed when the job finishes.

A server that stops puts its running job back in the queue (the worker stops too, keeping the generator's
checkpoint) and the next start resumes it; so does a crash (app.store.jobs.requeue_interrupted at start).
"""

from __future__ import annotations

import contextlib
import json
import shutil
import subprocess
import sys
import threading
from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings
from app.store import jobs as store
from app.store.maps import import_maps
from app.store.tables import Job, utc_now

POLL_S = 0.2
STDERR_TAIL = 2000


class JobRunner:
    def __init__(self, sessions: sessionmaker[Session], settings: Settings) -> None:
        self._sessions = sessions
        self._settings = settings
        self._jobs_dir = settings.data_dir / "jobs"
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="cuffguard-jobs", daemon=True)

    def start(self) -> None:
        self._jobs_dir.mkdir(mode=0o700, exist_ok=True)
        self._thread.start()

    def wake(self) -> None:
        """A job was queued or cancelled: look now rather than at the next poll."""
        self._wake.set()

    def stop(self, timeout_s: float = 15.0) -> None:
        self._stopping.set()
        self._wake.set()
        self._thread.join(timeout_s)

    def _loop(self) -> None:
        while not self._stopping.is_set():
            with self._sessions() as db:
                job = store.next_queued(db)
                if job is not None:
                    self._run(db, job)
                    continue
            self._wake.wait(1.0)
            self._wake.clear()

    def _run(self, db: Session, job: Job) -> None:
        db.refresh(job)
        if job.status != "queued":  # cancelled meanwhile
            return
        folder = self._jobs_dir / str(job.id)
        folder.mkdir(mode=0o700, exist_ok=True)
        request = {**job.request, "scheduler": self._settings.map_scheduler}  # where its slices run (settings)
        (folder / "request.json").write_text(json.dumps(request), encoding="utf-8")
        job.status, job.started_at = "running", job.started_at or utc_now()
        db.commit()
        with open(folder / "stderr.log", "wb") as err:
            proc = subprocess.Popen([sys.executable, "-m", "app.jobs.worker", str(folder)], stdout=err, stderr=err)
            while proc.poll() is None:
                if self._wake.wait(POLL_S):
                    self._wake.clear()
                db.refresh(job)
                if job.cancel_requested or self._stopping.is_set():
                    proc.terminate()
                self._read_progress(db, job, folder)
        if self._stopping.is_set() and not job.cancel_requested:
            job.status = "queued"  # resumed at the next start
            db.commit()
            return
        self._finish(db, job, folder, proc.returncode)

    def _read_progress(self, db: Session, job: Job, folder: Path) -> None:
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
            data = json.loads((folder / "progress.json").read_text(encoding="utf-8"))
            job.progress_done, job.progress_total = int(data["done"]), int(data["total"])
            db.commit()

    def _finish(self, db: Session, job: Job, folder: Path, returncode: int) -> None:
        out = folder / "maps.npz"
        if job.cancel_requested:
            job.status = "cancelled"
        elif returncode == 0 and out.is_file():
            try:
                with open(out, "rb") as source:
                    s = self._settings
                    row = import_maps(
                        db, s.maps_dir, s.tmp_dir, job.patient_id, source, f"generated-job{job.id}.npz", job.created_by,
                        s.max_upload_bytes,
                    )  # fmt: skip
                db.refresh(job)
                job.status, job.result_map_id = "succeeded", row.id
                job.progress_done = job.progress_total
            except Exception as exc:  # the patient archived meanwhile, a bad file: the job fails, the server goes on
                db.rollback()
                db.refresh(job)
                job.status, job.error = "failed", f"import of the generated maps failed: {exc}"
        else:
            tail = (folder / "stderr.log").read_bytes()[-STDERR_TAIL:].decode("utf-8", "replace")
            job.status, job.error = "failed", f"the generator exited with status {returncode}: {tail.strip()}"
        job.finished_at = utc_now()
        db.commit()
        shutil.rmtree(folder, ignore_errors=True)
