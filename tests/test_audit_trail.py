"""The audit trail's listener on a store of its own (no server): an entry commits and rolls back with its change,
who is the session's account, a plain table registered with row_describer gets create/update/delete entries."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import Integer, String, select
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

from app.store import audit_trail
from app.store.engine import make_engine, make_sessionmaker
from app.store.tables import AuditEntry, Base, User


class _Other(DeclarativeBase):
    pass


class Note(_Other):
    """A plain table of the test's own (its own metadata: the store's stays as the migrations build it)."""

    __tablename__ = "notes"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int | None] = mapped_column(Integer)
    text: Mapped[str] = mapped_column(String(50))
    created_by: Mapped[str] = mapped_column(String(20), default="x")


@pytest.fixture
def sessions(tmp_path: Path) -> sessionmaker[Session]:
    engine = make_engine(tmp_path / "store.sqlite3")
    Base.metadata.create_all(engine)
    _Other.metadata.create_all(engine)
    audit_trail.register(Note, audit_trail.row_describer("note"))
    yield make_sessionmaker(engine)
    del audit_trail.AUDITED[Note]
    engine.dispose()


def actions(db: Session) -> list[tuple[str, str, object, object]]:
    return [(e.action, e.actor, e.old, e.new) for e in db.scalars(select(AuditEntry).order_by(AuditEntry.id))]


def test_an_entry_commits_and_rolls_back_with_its_change(sessions: sessionmaker[Session]) -> None:
    with sessions() as db:
        admin = User(username="ann", password_hash="-", role="clinician", is_admin=True)
        db.add(admin)
        db.commit()  # no actor yet: the server made it
        audit_trail.set_actor(db, admin)
        db.add(User(username="bob", password_hash="-", role="service"))
        db.flush()  # written by the flush...
        assert [a[0] for a in actions(db)] == ["user.create", "user.create"]
        db.rollback()  # ...and gone with the change
        assert [(a, who) for a, who, _, _ in actions(db)] == [("user.create", "server")]
        assert db.scalar(select(User).where(User.username == "bob")) is None
        admin.active = False
        db.commit()
    with sessions() as db:
        assert actions(db)[-1] == ("user.deactivate", "ann", {"active": True}, {"active": False})


def test_a_registered_table_gets_create_update_delete(sessions: sessionmaker[Session]) -> None:
    with sessions() as db:
        note = Note(patient_id=7, text="first")
        db.add(note)
        db.commit()
        note.text = "second"
        db.commit()
        note.created_by = "y"  # a quiet column: no entry
        db.commit()
        db.delete(note)
        db.commit()
        assert actions(db) == [
            ("note.create", "server", None, {"patient_id": 7, "text": "first"}),
            ("note.update", "server", {"text": "first"}, {"text": "second"}),
            ("note.delete", "server", {"patient_id": 7, "text": "second"}, None),
        ]
        assert {e.patient_id for e in db.scalars(select(AuditEntry))} == {7}
