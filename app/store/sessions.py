"""Sessions in the store: create (validated into a SessionConfig), read, list, and state changes.

The SessionConfig is built and validated at create time with server-chosen paths (the maps' stored file,
DATA/sessions/<id>.mcap for the log), so a session that was created can be started; the ports are added at
start (app/sessions/supervisor.py).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any
from zoneinfo import ZoneInfo

from pydantic import ValidationError
from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from app.core.errors import Conflict, InvalidInput, NotFound, plain_message
from app.core.robots import FriRobot
from app.models.patient import RangeOfMotion
from app.models.sessions import ACTIVE, SessionCreate, SessionPublic
from app.store import plans
from app.store.maps import get_maps, latest_maps, stored_path
from app.store.patients import control_profile, get_active_patient
from app.store.plan_apply import apply_plan
from app.store.session_checks import check_held_angles, check_reachable, patient_threshold
from app.store.session_robot import session_backend
from app.store.tables import SessionRecord, utc_now
from controller.control.config import SessionConfig


def sessions_dir(data_dir: Path) -> Path:
    return data_dir / "sessions"


def log_path(data_dir: Path, session_id: int) -> Path:
    return sessions_dir(data_dir) / f"{int(session_id)}.mcap"


def foxglove_port(row: SessionRecord) -> int | None:
    """The loopback port of the session's live Foxglove server (a server with --foxglove-live gives it one at
    start), or None: never served live. Only the relay (app/api/routes/foxglove_proxy.py) uses the number."""
    port = (row.config or {}).get("foxglove_port")
    return port if isinstance(port, int) and not isinstance(port, bool) else None


def to_public(row: SessionRecord, summary: dict[str, Any] | None = None) -> SessionPublic:
    data = {**row.request, "map_id": row.map_id}
    data.update(
        id=row.id, robot=row.robot, status=row.status, reason=row.reason, unresponsive=row.unresponsive,
        exit_code=row.exit_code, created_by=row.created_by, created_at=row.created_at, started_at=row.started_at,
        finished_at=row.finished_at, summary=summary,
        foxglove_live=foxglove_port(row) is not None and row.status in ACTIVE,  # as the relay accepts it
    )  # fmt: skip
    return SessionPublic.model_validate(data)


def _config(data: SessionCreate, profile: dict[str, Any], maps: Path, threshold: Any, rom: RangeOfMotion,
            log: Path, backend: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    stiffness = data.stiffness.model_dump(exclude_none=True)
    rom_deg = rom.for_controller()
    values: dict[str, Any] = {
        "patient": profile, "maps_path": str(maps), "threshold": threshold, "mode": data.mode,
        "mode_ar_deg": data.mode_ar_deg, "mode_pe_deg": data.mode_pe_deg, "mode_se_deg": data.mode_se_deg,
        "rom_ar_deg": rom_deg.ar, "rom_pe_deg": rom_deg.pe, "rom_se_deg": rom_deg.se,
        "duration_s": data.duration_s, **backend,
        "log_path": str(log), "telemetry_rate_hz": 50.0, **stiffness,
    }  # fmt: skip
    try:
        return SessionConfig.model_validate(values).model_dump(mode="json")
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(map(str, err["loc"])) or "body"
        raise InvalidInput(f"{field}: {plain_message(str(err['msg']))}", field=f"body.{field}") from exc


def create_session(db: Session, data_dir: Path, maps_dir: Path, data: SessionCreate, by: str,
                   fri_robot: FriRobot | None = None, log_patient_name: bool = False,
                   clinic_zone: str = "UTC") -> SessionRecord:  # fmt: skip
    """A new session (validated into its SessionConfig); on `fri`, the server's robot over FRI (None: refused).
    Its log names the patient by id, or by name with `log_patient_name` (app.store.patients.control_profile).
    From a plan (data.plan_id), the week after surgery counts to today in `clinic_zone` (an IANA name)."""
    robot, backend = session_backend(data, fri_robot)
    patient = get_active_patient(db, data.patient_id)
    rom = RangeOfMotion.model_validate(patient.range_of_motion)
    plan: dict[str, Any] | None = None
    if data.plan_id is not None:
        plan_now = plans.to_public(plans.get_plan(db, data.plan_id))
        today = utc_now().astimezone(ZoneInfo(clinic_zone)).date()  # the clinic's calendar day
        from_plan = apply_plan(plan_now, data, rom, patient.surgery_date, today)
        data, rom, plan = from_plan.request, from_plan.range_of_motion or rom, from_plan.applied.model_dump(mode="json")
    maps = get_maps(db, patient.id, data.map_id) if data.map_id is not None else latest_maps(db, patient.id)
    if data.threshold is None and patient.threshold is None:
        raise InvalidInput(f"threshold: patient {patient.id} has none set; give one", field="body.threshold")
    threshold = data.threshold or patient_threshold(patient)
    check_held_angles(data, rom, "the patient's range of motion" + (" narrowed by the plan's" if plan else ""))
    check_reachable(data, patient)
    request = data.model_dump(mode="json") | {
        "map_id": maps.id, "threshold": threshold.model_dump(mode="json"), "plan": plan,
        "range_of_motion": rom.model_dump(mode="json"),
    }  # fmt: skip
    row = SessionRecord(
        patient_id=patient.id, map_id=maps.id, robot=robot, status="created", reason="",
        request=request, config={}, unresponsive=False, created_by=by,
    )  # fmt: skip
    db.add(row)
    db.flush()
    profile = control_profile(patient, log_patient_name)
    row.config = _config(
        data, profile, stored_path(maps_dir, maps), threshold.for_zones(tuple(maps.tendons)), rom,
        log_path(data_dir, row.id), backend,
    )  # fmt: skip
    db.commit()
    return row


def get_session(db: Session, session_id: int) -> SessionRecord:
    row = db.get(SessionRecord, session_id)
    if row is None:
        raise NotFound(f"no session {session_id}", field="session_id")
    return row


def delete_unstarted(db: Session, session_id: int) -> None:
    """Delete a session that was never started (status `created`: no control process, no log). 409 for any other
    status: a session that ran keeps its record and log. One conditional DELETE, so a start racing with it
    either wins (409 here) or finds no session."""
    row = get_session(db, session_id)
    result = db.execute(delete(SessionRecord).where(SessionRecord.id == session_id, SessionRecord.status == "created"))
    if getattr(result, "rowcount", 0) != 1:
        db.rollback()
        raise Conflict(f"session {session_id} is {row.status}; only a session that never started can be deleted")
    db.commit()


def list_sessions(db: Session, patient_id: int | None = None) -> list[SessionRecord]:
    query = select(SessionRecord).order_by(SessionRecord.id)
    if patient_id is not None:
        query = query.where(SessionRecord.patient_id == patient_id)
    return list(db.scalars(query))


def active_on_robot(db: Session, robot: str) -> SessionRecord | None:
    query = select(SessionRecord).where(SessionRecord.robot == robot, SessionRecord.status.in_(ACTIVE))
    return db.scalar(query.limit(1))


def active_sessions(db: Session) -> list[SessionRecord]:
    return list(db.scalars(select(SessionRecord).where(SessionRecord.status.in_(ACTIVE)).order_by(SessionRecord.id)))


def check_can_start(db: Session, row: SessionRecord) -> None:
    if row.status != "created":
        raise Conflict(f"session {row.id} is {row.status}; only a created session can be started")
    get_active_patient(db, row.patient_id)  # archived since the session was created: read-only, no session (409)
    other = active_on_robot(db, row.robot)
    if other is not None:
        raise Conflict(f"robot {row.robot} runs session {other.id} ({other.status}); stop it first")


def mark_ended(db: Session, row: SessionRecord, status: str, reason: str, exit_code: int | None) -> None:
    row.status, row.reason, row.exit_code, row.finished_at = status, reason[:4000], exit_code, utc_now()
    row.unresponsive = False
    db.commit()
