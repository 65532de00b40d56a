"""The SQLite engine: one file in the data folder, WAL journal, synchronous=FULL, foreign keys on.

WAL + synchronous=FULL: a committed transaction is on disk before commit returns (a crash or power loss
keeps it), and a crash mid-transaction leaves the database as of the last commit (SQLite's journal is
atomic). Built in the app's lifespan, never at import time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker

from app.store import audit_trail


def make_engine(db_path: Path) -> Engine:
    engine = create_engine(f"sqlite:///{db_path}", connect_args={"check_same_thread": False, "timeout": 10.0})

    @event.listens_for(engine, "connect")
    def _pragmas(dbapi_connection: Any, _record: Any) -> None:
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=FULL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute("PRAGMA busy_timeout=10000")
        cursor.close()

    return engine


def make_sessionmaker(engine: Engine) -> sessionmaker[Session]:
    """Sessions whose changes of audited tables write the audit trail in their own transaction (audit_trail)."""
    maker = sessionmaker(engine, expire_on_commit=False)
    audit_trail.install(maker)
    return maker
