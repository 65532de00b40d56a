"""Therapy plans in the store: create, read, list (those that apply to a patient: clinic-wide and its own),
replace, delete. Each write is checked whole (app.store.plan_checks) first; the phases are kept in week order.
Every write is in the store's audit trail too (app.store.audit_trail: plan.create, plan.update with the columns
that changed, plan.delete; who: the request's account)."""

from __future__ import annotations

from typing import Any

from sqlalchemy import or_, select
from sqlalchemy.orm import Session

from app.core.errors import NotFound
from app.models.plans import PlanBase, PlanPublic
from app.store.audit_trail import register, row_describer
from app.store.patients import get_active_patient
from app.store.plan_checks import check_plan
from app.store.tables import Plan, utc_now

_BASE_FIELDS = tuple(PlanBase.model_fields)


def to_public(row: Plan) -> PlanPublic:
    data: dict[str, Any] = {f: getattr(row, f) for f in _BASE_FIELDS}
    data.update(id=row.id, created_by=row.created_by, created_at=row.created_at, updated_by=row.updated_by,
                updated_at=row.updated_at)  # fmt: skip
    return PlanPublic.model_validate(data)


def _columns(db: Session, data: PlanBase) -> dict[str, Any]:
    check_plan(data)
    if data.patient_id is not None:
        get_active_patient(db, data.patient_id)  # 404, or 409 if archived (read-only)
    fields = data.model_dump(mode="json")
    fields["phases"] = sorted(fields["phases"], key=lambda p: p["from_week"])
    return fields


def create_plan(db: Session, data: PlanBase, by: str) -> Plan:
    now = utc_now()
    row = Plan(**_columns(db, data), created_by=by, created_at=now, updated_by=by, updated_at=now)
    db.add(row)
    db.commit()
    return row


def get_plan(db: Session, plan_id: int) -> Plan:
    row = db.get(Plan, plan_id)
    if row is None:
        raise NotFound(f"no therapy plan {plan_id}", field="plan_id")
    return row


def list_plans(db: Session, patient_id: int | None = None, own_only: bool = False) -> list[Plan]:
    """Every plan; with `patient_id`, those that apply to that patient (clinic-wide and its own), or with
    `own_only` its own only. Clinic-wide first, then by name."""
    query = select(Plan)
    if patient_id is not None:
        own = Plan.patient_id == patient_id
        query = query.where(own if own_only else or_(own, Plan.patient_id.is_(None)))
    return list(db.scalars(query.order_by(Plan.patient_id.is_not(None), Plan.name, Plan.id)))


def replace_plan(db: Session, plan_id: int, data: PlanBase, by: str) -> tuple[PlanPublic, Plan]:
    """(the plan before, the plan now)."""
    row = get_plan(db, plan_id)
    before = to_public(row)
    for name, value in _columns(db, data).items():
        setattr(row, name, value)
    row.updated_by, row.updated_at = by, utc_now()
    db.commit()
    return before, row


def delete_plan(db: Session, plan_id: int) -> PlanPublic:
    """Delete it; the plan as it was. Sessions made from it keep its id and name (and what they took from it)."""
    row = get_plan(db, plan_id)
    before = to_public(row)
    db.delete(row)
    db.commit()
    return before


register(Plan, row_describer("plan"))  # plan.create, plan.update (the changed columns), plan.delete
