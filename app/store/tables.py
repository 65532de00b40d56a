"""The tables (SQLAlchemy ORM). Schema changes go through a migration in app/migrations/versions/.

Times are stored as UTC; strain in percent, lengths in m, mass in kg, angles in degrees (JSON columns hold
the per-patient range of motion and thresholds as the API models dump them).
"""

from __future__ import annotations

from datetime import UTC, date, datetime
from typing import Any

from sqlalchemy import JSON, Boolean, Date, DateTime, Float, ForeignKey, Integer, String, Text, TypeDecorator, false
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column


class UTCDateTime(TypeDecorator[datetime]):
    """An aware UTC datetime (SQLite keeps naive ones: stored naive in UTC, read back as UTC)."""

    impl = DateTime
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.astimezone(UTC).replace(tzinfo=None)

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        return None if value is None else value.replace(tzinfo=UTC)


NO_ID_REUSE: dict[str, Any] = {"sqlite_autoincrement": True}  # ids are never reused (AUTOINCREMENT)


def utc_now() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    pass


class User(Base):
    __tablename__ = "users"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    password_hash: Mapped[str] = mapped_column(String(255))
    role: Mapped[str] = mapped_column(String(16))  # clinician | patient | service
    patient_id: Mapped[int | None] = mapped_column(ForeignKey("patients.id"))  # the patient of a patient account
    active: Mapped[bool] = mapped_column(Boolean, default=True)  # false: deactivated, its tokens fail at once
    # may manage accounts and read the audit trail (clinicians only; the first start's account has it)
    is_admin: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    # the server made this password (the first start's one-time password): every route but changing it is 403
    must_change_password: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)


class Patient(Base):
    __tablename__ = "patients"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    upper_arm_length_m: Mapped[float] = mapped_column(Float)
    # unused (no longer in the API: the brace geometry and upper_arm_length_m fix it); the column stays so that
    # existing databases need no migration
    length_shoulder_to_ee_m: Mapped[float | None] = mapped_column(Float)
    body_mass_kg: Mapped[float] = mapped_column(Float)
    affected_side: Mapped[str] = mapped_column(String(8))
    p_base_shoulder_m: Mapped[list[float]] = mapped_column(JSON)
    R_base_shoulder: Mapped[list[list[float]]] = mapped_column(JSON)
    range_of_motion: Mapped[dict[str, Any]] = mapped_column(JSON)
    threshold: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    notes: Mapped[str] = mapped_column(Text, default="")
    archived: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    # the clinic's identifiers (app.models.patient_identity); the record number is unique (also without case: the
    # store checks that), NULL for none
    record_number: Mapped[str | None] = mapped_column(String(40), unique=True, index=True)
    date_of_birth: Mapped[date | None] = mapped_column(Date)
    diagnosis: Mapped[str] = mapped_column(String(300), default="", server_default="")
    surgery_date: Mapped[date | None] = mapped_column(Date)
    # (use_alter: users and patients refer to each other; the name is the migration's)
    responsible_clinician_id: Mapped[int | None] = mapped_column(
        ForeignKey("users.id", use_alter=True, name="fk_patients_responsible_clinician"), index=True
    )


class ThresholdChange(Base):
    __tablename__ = "threshold_changes"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id"), index=True)
    changed_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    changed_by: Mapped[str] = mapped_column(String(64))
    old: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    new: Mapped[dict[str, Any]] = mapped_column(JSON)
    reason: Mapped[str] = mapped_column(Text, default="")


class StrainMapFile(Base):
    __tablename__ = "strain_maps"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id"), index=True)
    file_name: Mapped[str] = mapped_column(String(64), unique=True)  # server-chosen, in DATA/maps/
    label: Mapped[str] = mapped_column(String(200))  # for display only; never used as a path
    sha256: Mapped[str] = mapped_column(String(64))
    size_bytes: Mapped[int] = mapped_column(Integer)
    tendons: Mapped[list[str]] = mapped_column(JSON)
    grid: Mapped[dict[str, Any]] = mapped_column(JSON)
    levels: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    created_by: Mapped[str] = mapped_column(String(64))


class ServerState(Base):
    """Key-value facts about this data folder (e.g. that the demo patient was imported)."""

    __tablename__ = "server_state"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    value: Mapped[str] = mapped_column(Text)


class Job(Base):
    """A background job (strain-map generation) with its progress. Part B's supervisor may reuse the pattern."""

    __tablename__ = "jobs"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id"), index=True)
    kind: Mapped[str] = mapped_column(String(32))  # maps.generate
    status: Mapped[str] = mapped_column(String(16), index=True)  # queued | running | succeeded | failed | cancelled
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    progress_done: Mapped[int] = mapped_column(Integer, default=0)  # poses computed
    progress_total: Mapped[int] = mapped_column(Integer, default=0)  # poses in all
    result_map_id: Mapped[int | None] = mapped_column(ForeignKey("strain_maps.id", ondelete="SET NULL"))
    error: Mapped[str] = mapped_column(Text, default="")
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    created_by: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class AuditEntry(Base):
    """One change that matters, written in the transaction of the change itself (app/store/audit_trail.py):
    who (`actor`, and `actor_id` when an account), when (UTC), the action, its target, the old and new values."""

    __tablename__ = "audit_entries"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now, index=True)
    actor: Mapped[str] = mapped_column(String(64), index=True)  # a username, or "server"
    actor_id: Mapped[int | None] = mapped_column(Integer)  # the account's id (no foreign key: entries outlive it)
    action: Mapped[str] = mapped_column(String(64), index=True)  # e.g. threshold.set, session.stop, login.failed
    target_type: Mapped[str] = mapped_column(String(32))  # patient | session | maps | user | ...
    target_id: Mapped[int | None] = mapped_column(Integer)
    patient_id: Mapped[int | None] = mapped_column(Integer, index=True)  # the patient concerned, if any
    old: Mapped[Any] = mapped_column(JSON, nullable=True)
    new: Mapped[Any] = mapped_column(JSON, nullable=True)
    detail: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # e.g. the reason, the address of a login


class SessionRecord(Base):
    """A session: one control process of one patient on one robot (app/sessions/supervisor.py runs it)."""

    __tablename__ = "sessions"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id"), index=True)
    map_id: Mapped[int | None] = mapped_column(ForeignKey("strain_maps.id", ondelete="SET NULL"), index=True)
    robot: Mapped[str] = mapped_column(String(64), index=True)  # one active session per robot
    status: Mapped[str] = mapped_column(String(16), index=True)  # created|running|paused|stopping|finished|...
    reason: Mapped[str] = mapped_column(Text, default="")
    request: Mapped[dict[str, Any]] = mapped_column(JSON)  # the SessionCreate as given, with defaults filled
    config: Mapped[dict[str, Any]] = mapped_column(JSON)  # the SessionConfig (server paths; ports set at start)
    pid: Mapped[int | None] = mapped_column(Integer)
    telemetry_port: Mapped[int | None] = mapped_column(Integer)
    command_port: Mapped[int | None] = mapped_column(Integer)
    exit_code: Mapped[int | None] = mapped_column(Integer)
    unresponsive: Mapped[bool] = mapped_column(Boolean, default=False)
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # the log's summary, once the session ended
    created_by: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class Plan(Base):
    """A therapy plan: a session preset of one patient or of the clinic (patient_id NULL), with the phases of its
    protocol by weeks after surgery (app.models.plans; JSON columns hold the API models' dumps)."""

    __tablename__ = "plans"
    __table_args__ = NO_ID_REUSE

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    patient_id: Mapped[int | None] = mapped_column(ForeignKey("patients.id"), index=True)  # NULL: clinic-wide
    mode: Mapped[str] = mapped_column(String(32))
    mode_ar_deg: Mapped[float | None] = mapped_column(Float)
    mode_pe_deg: Mapped[float | None] = mapped_column(Float)
    mode_se_deg: Mapped[float | None] = mapped_column(Float)
    stiffness: Mapped[dict[str, Any]] = mapped_column(JSON)  # N/m, Nm/rad
    duration_s: Mapped[float] = mapped_column(Float)
    threshold: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # percent
    range_of_motion: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # degrees
    phases: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    notes: Mapped[str] = mapped_column(Text, default="")
    created_by: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    updated_by: Mapped[str] = mapped_column(String(64))
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
