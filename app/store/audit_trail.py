"""The audit trail in the store: every change that matters, written in the same transaction as the change.

Two ways in:
- automatic: install(maker) puts a listener on the store's sessions that turns every flushed insert, update and
  delete of an audited table (patients, threshold changes, strain maps, sessions, users, plans, any table given to
  `register`, e.g. with a `row_describer`) into entries, inserted by the flush itself on its own connection: an
  entry commits or rolls back with its change (no change without its entry, no entry without its change).
- explicit: record(db, ...) adds an entry for what is not a row change (a login); it commits with the
  caller's next commit.

Who: the author the row itself names (a threshold change's changed_by, a map set's created_by), else the account
whose token the request carried (set_actor, called by the token check), else "server" (the session supervisor,
the first start). When: UTC. Values are JSON; a password is never in an entry (only that it changed).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from datetime import date, datetime
from typing import Any, Literal

from sqlalchemy import event, insert, inspect, select
from sqlalchemy.orm import Session, sessionmaker

from app.store.tables import AuditEntry, Patient, Plan, SessionRecord, StrainMapFile, ThresholdChange, User, utc_now
from controller.control.config import SessionConfig

Kind = Literal["insert", "update", "delete"]
Changes = dict[str, tuple[Any, Any]]  # column -> (old, new), only columns whose value changed
SERVER = "server"  # the author of what no account did (the session supervisor, the first start)
_ACTOR = "cuffguard_actor"  # Session.info key: (user id, username) of the request's account
_STORED = "cuffguard_audit_stored"  # Session.info key, during a flush: old values read from the store


@dataclass(frozen=True)
class Entry:
    """What a describer makes of one row change; actor None: the request's account (or SERVER)."""

    action: str
    target_type: str
    target_id: int | None
    patient_id: int | None = None
    old: Any = None
    new: Any = None
    detail: dict[str, Any] | None = None
    actor: str | None = None


Describer = Callable[[Any, Kind, Changes, Session], list[Entry]]
AUDITED: dict[type, Describer] = {}


def register(table: type, describe: Describer) -> None:
    """Audit every change of `table`'s rows: describe(row, kind, changes, session) -> the entries to write."""
    AUDITED[table] = describe


_ROW_QUIET = frozenset({"id", "created_at", "updated_at", "created_by", "updated_by"})


def row_describer(target_type: str, quiet: frozenset[str] = _ROW_QUIET) -> Describer:
    """The describer of a plain table (`register(Plan, row_describer("plan"))`): `<type>.create` with its fields,
    `<type>.update` with the changed ones before and after, `<type>.delete` with its fields before; the patient
    is its `patient_id` column, if it has one; columns in `quiet` are left out."""

    def describe(row: Any, kind: Kind, changes: Changes, _db: Session) -> list[Entry]:
        patient_id = getattr(row, "patient_id", None)
        if kind == "update":
            changed = {k: v for k, v in changes.items() if k not in quiet}
            if not changed:
                return []
            old, new = {k: v[0] for k, v in changed.items()}, {k: v[1] for k, v in changed.items()}
            return [Entry(f"{target_type}.update", target_type, row.id, patient_id, old, new)]
        fields = {a.key: getattr(row, a.key) for a in inspect(row).mapper.column_attrs if a.key not in quiet}
        if kind == "insert":
            return [Entry(f"{target_type}.create", target_type, row.id, patient_id, None, fields)]
        return [Entry(f"{target_type}.delete", target_type, row.id, patient_id, fields, None)]

    return describe


def set_actor(db: Session, user: User) -> None:
    """The account whose changes `db` makes from now on (the token check calls it)."""
    db.info[_ACTOR] = (user.id, user.username)


def actor_of(db: Session) -> tuple[int | None, str]:
    actor: tuple[int | None, str] = db.info.get(_ACTOR, (None, SERVER))
    return actor


def record(db: Session, entry: Entry) -> None:
    """Add `entry` to `db`: written with the caller's next commit (and dropped by a rollback)."""
    db.add(AuditEntry(**_row(db, entry)))


def _json(value: Any) -> Any:
    if isinstance(value, date):  # and datetime
        return value.isoformat()
    if isinstance(value, dict):
        return {str(k): _json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json(v) for v in value]
    return value


def _row(db: Session, entry: Entry) -> dict[str, Any]:
    actor_id, actor = actor_of(db)
    if entry.actor is not None and entry.actor != actor:
        actor_id, actor = None, entry.actor
    return {
        "at": utc_now(), "actor": actor[:64], "actor_id": actor_id, "action": entry.action,
        "target_type": entry.target_type, "target_id": entry.target_id, "patient_id": entry.patient_id,
        "old": _json(entry.old), "new": _json(entry.new), "detail": _json(entry.detail),
    }  # fmt: skip


def _changes(obj: Any, stored: dict[str, Any]) -> Changes:
    state = inspect(obj)
    changes: Changes = {}
    for attr in state.mapper.column_attrs:
        history = state.attrs[attr.key].history
        if not history.has_changes():
            continue
        old = history.deleted[0] if history.deleted else stored.get(attr.key)
        new = history.added[0] if history.added else None
        if old != new:
            changes[attr.key] = (old, new)
    return changes


def _entries(db: Session) -> Iterable[dict[str, Any]]:
    for kind, objects in (("insert", db.new), ("update", db.dirty), ("delete", db.deleted)):
        for obj in objects:
            describe = AUDITED.get(type(obj))
            if describe is None:
                continue
            changes = _changes(obj, db.info.get(_STORED, {}).get(id(obj), {})) if kind == "update" else {}
            if kind == "update" and not changes:
                continue
            for entry in describe(obj, kind, changes, db):  # type: ignore[arg-type]
                yield _row(db, entry)


def _before_flush(db: Session, _context: Any, _instances: Any) -> None:
    """Read the stored value of every changed column of an audited row whose old value is not in memory (it was
    set while expired, e.g. after a rollback): its entry's `old` (after the flush the store has only the new)."""
    stored: dict[int, dict[str, Any]] = {}
    for obj in db.dirty:
        if type(obj) not in AUDITED:
            continue
        state = inspect(obj)
        keys = [a.key for a in state.mapper.column_attrs
                if state.attrs[a.key].history.added and not state.attrs[a.key].history.deleted]  # fmt: skip
        if not keys or state.identity is None:
            continue
        columns = [state.mapper.get_property(k).columns[0] for k in keys]
        where = [c == v for c, v in zip(state.mapper.primary_key, state.identity, strict=True)]
        row = db.connection().execute(select(*columns).where(*where)).one_or_none()
        if row is not None:
            stored[id(obj)] = dict(zip(keys, row, strict=True))
    db.info[_STORED] = stored


def _after_flush(db: Session, _context: Any) -> None:
    rows = list(_entries(db))
    db.info.pop(_STORED, None)
    if rows:
        db.connection().execute(insert(AuditEntry), rows)


def install(maker: sessionmaker[Session]) -> None:
    """Audit the changes of every session `maker` makes."""
    event.listen(maker, "before_flush", _before_flush)
    event.listen(maker, "after_flush", _after_flush)


def entries(
    db: Session, patient_id: int | None = None, actor: str | None = None, action: str | None = None,
    since: datetime | None = None, until: datetime | None = None, limit: int = 500,
) -> list[AuditEntry]:  # fmt: skip
    """Entries newest first; `action` matches a whole action or a family ("session" -> session.*)."""
    query = select(AuditEntry)
    if patient_id is not None:
        query = query.where(AuditEntry.patient_id == patient_id)
    if actor is not None:
        query = query.where(AuditEntry.actor == actor)
    if action is not None:
        query = query.where((AuditEntry.action == action) | AuditEntry.action.startswith(f"{action}."))
    if since is not None:
        query = query.where(AuditEntry.at >= since)
    if until is not None:
        query = query.where(AuditEntry.at < until)
    return list(db.scalars(query.order_by(AuditEntry.id.desc()).limit(limit)))


# what is audited ----------------------------------------------------------------------------------------------
_PATIENT_QUIET = frozenset({"id", "created_at", "updated_at", "threshold", "length_shoulder_to_ee_m"})


def _patient(p: Patient, kind: Kind, changes: Changes, _db: Session) -> list[Entry]:
    """Profile and range-of-motion edits, archive and restore (thresholds: their own entries)."""
    if kind == "insert":
        fields = {a.key: getattr(p, a.key) for a in inspect(p).mapper.column_attrs if a.key not in _PATIENT_QUIET}
        return [Entry("patient.create", "patient", p.id, p.id, None, fields)]
    if kind == "delete":
        return [Entry("patient.delete", "patient", p.id, p.id, {"name": p.name}, None)]
    changed = {k: v for k, v in changes.items() if k not in _PATIENT_QUIET}
    out = []
    if "archived" in changed:
        _, archived = changed.pop("archived")
        out.append(Entry("patient.archive" if archived else "patient.restore", "patient", p.id, p.id,
                         {"archived": not archived}, {"archived": bool(archived)}))  # fmt: skip
    if changed:
        old = {k: v[0] for k, v in changed.items()}
        new = {k: v[1] for k, v in changed.items()}
        out.append(Entry("patient.update", "patient", p.id, p.id, old, new))
    return out


def _threshold(c: ThresholdChange, kind: Kind, _changes: Changes, _db: Session) -> list[Entry]:
    if kind != "insert":
        return []
    return [Entry("threshold.set", "patient", c.patient_id, c.patient_id, c.old, c.new, {"reason": c.reason},
                  actor=c.changed_by)]  # fmt: skip


def _maps(m: StrainMapFile, kind: Kind, _changes: Changes, _db: Session) -> list[Entry]:
    facts = {"label": m.label, "sha256": m.sha256, "size_bytes": m.size_bytes, "tendons": m.tendons}
    if kind == "insert":
        return [Entry("maps.import", "maps", m.id, m.patient_id, None, facts, actor=m.created_by)]
    if kind == "delete":
        return [Entry("maps.delete", "maps", m.id, m.patient_id, facts, None)]
    return []


_SESSION_COMMANDS = {("created", "running"): "session.start", ("running", "paused"): "session.pause",
                     ("paused", "running"): "session.resume"}  # fmt: skip
_SESSION_ENDED = frozenset({"finished", "failed", "safe_state"})


_STIFFNESS = ("k_high_pos", "k_high_rot", "k_low_pos", "k_low_rot")
_SESSION_CREATED = ("mode", "threshold", "mode_ar_deg", "mode_pe_deg", "mode_se_deg", "range_of_motion",
                    "duration_s", "backend")  # fmt: skip


def _session_created(s: SessionRecord) -> dict[str, Any]:
    """What a new session was created with, its safety parameters included, so that an unusual one (a soft
    stiffness, a long duration, a wide range of motion) shows in the trail: mode, threshold, held angles (degrees,
    null: not held), range of motion (degrees, the patient's narrowed by a plan's), duration (s), backend kind,
    robot, maps and the four stiffnesses as the session runs them (N/m, Nm/rad; an unset one at its default)."""
    given = s.request.get("stiffness") or {}
    stiffness = {k: given.get(k) if given.get(k) is not None else SessionConfig.model_fields[k].default
                 for k in _STIFFNESS}  # fmt: skip
    return {k: s.request.get(k) for k in _SESSION_CREATED} | {"robot": s.robot, "map_id": s.map_id} | stiffness


def _session(s: SessionRecord, kind: Kind, changes: Changes, _db: Session) -> list[Entry]:
    """Create, delete, the commands (start, pause, resume, stop, a new threshold) and how it ended."""
    if kind == "insert":
        return [Entry("session.create", "session", s.id, s.patient_id, None, _session_created(s))]
    if kind == "delete":
        return [Entry("session.delete", "session", s.id, s.patient_id, {"status": s.status}, None)]
    out = []
    if "status" in changes:
        old, new = changes["status"]
        action = _SESSION_COMMANDS.get((old, new))
        if action is None:
            action = "session.stop" if new == "stopping" else "session.end" if new in _SESSION_ENDED else ""
        if action:
            detail = {"reason": s.reason} if action == "session.end" and s.reason else None
            out.append(Entry(action, "session", s.id, s.patient_id, {"status": old}, {"status": new}, detail))
    if "request" in changes:
        old_request, new_request = changes["request"]
        old_t, new_t = (old_request or {}).get("threshold"), (new_request or {}).get("threshold")
        if old_t != new_t:
            out.append(Entry("session.threshold", "session", s.id, s.patient_id, old_t, new_t))
    return out


_USER_SHOWN = ("username", "role", "patient_id", "active", "is_admin", "must_change_password")


def _user(u: User, kind: Kind, changes: Changes, db: Session) -> list[Entry]:
    """Accounts: create, deactivate and reactivate, the admin right, a password changed or reset (never its
    value: only that it changed)."""
    if kind == "insert":
        return [Entry("user.create", "user", u.id, None, None, {k: getattr(u, k) for k in _USER_SHOWN})]
    if kind == "delete":
        return [Entry("user.delete", "user", u.id, None, {"username": u.username}, None)]
    old = {k: v[0] for k, v in changes.items() if k in _USER_SHOWN}
    new = {k: v[1] for k, v in changes.items() if k in _USER_SHOWN}
    if "active" in changes:
        action = "user.reactivate" if changes["active"][1] else "user.deactivate"
    elif "password_hash" in changes:
        action = "user.password_change" if actor_of(db)[0] == u.id else "user.password_reset"
    else:
        action = "user.update"
    if "password_hash" in changes:
        new["password"] = "changed"
    if not new:
        return []
    return [Entry(action, "user", u.id, None, old, new, {"username": u.username})]


register(Patient, _patient)
register(ThresholdChange, _threshold)
register(StrainMapFile, _maps)
register(SessionRecord, _session)
register(User, _user)
register(Plan, row_describer("plan"))  # therapy plans: create, replace (the fields that changed), delete
