"""What the app's lifespan builds and the requests share: settings, the store, the token secret, the job runner,
the session supervisor, the login limits, and the two thread pools of their own: password hashing (logins) and
the safety lane (pause, stop), so that neither waits in the shared pool behind the other or any request."""

from __future__ import annotations

import contextlib
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings
from app.core.login_limits import LoginLimiter
from app.core.password_pool import PasswordPool
from app.jobs.runner import JobRunner
from app.sessions.supervisor import SessionSupervisor


@dataclass(frozen=True)
class AppContext:
    settings: Settings
    engine: Engine
    sessions: sessionmaker[Session]
    secret: str
    jobs: JobRunner
    supervisor: SessionSupervisor
    lock_fd: int  # the data folder's lock (app.main.lock_data_dir)
    logins: LoginLimiter = field(default_factory=LoginLimiter)
    password_pool: PasswordPool = field(default_factory=PasswordPool)
    safety_lane: ThreadPoolExecutor = field(
        default_factory=lambda: ThreadPoolExecutor(max_workers=2, thread_name_prefix="cuffguard-safety")
    )

    def close(self) -> None:
        self.password_pool.shutdown()
        self.safety_lane.shutdown(wait=False)
        self.engine.dispose()
        with contextlib.suppress(OSError):
            os.close(self.lock_fd)
