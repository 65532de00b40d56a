"""Therapy plans: list, create, read, replace, delete. Clinicians write them (each write in the audit trail, with
who and the plan before and after); service accounts read them; a patient account reads only its own patient's.
A session is made from one with POST /api/sessions {"plan_id": ...} (app.store.plan_apply)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, status

from app.api.deps import ClinicianUser, ContextDep, CurrentUser, DbDep
from app.core.audit import audit
from app.core.errors import Forbidden
from app.models.ids import ID_TEXT, MAX_ID
from app.models.plans import PlanCreate, PlanPublic, PlanUpdate
from app.store import plans
from app.store.tables import Plan, User

router = APIRouter(prefix="/api/plans", tags=["plans"])
PlanId = Annotated[int, ID_TEXT, Path(ge=1, le=MAX_ID, description="plan id")]
PATIENT_ONLY_OWN = "a patient account may read only the plans made for its own patient"


def _readable(row: Plan, user: User) -> Plan:
    if user.role == "patient" and (row.patient_id is None or row.patient_id != user.patient_id):
        raise Forbidden(PATIENT_ONLY_OWN)
    return row


@router.get("", response_model=list[PlanPublic])
def list_plans(
    user: CurrentUser,
    db: DbDep,
    patient_id: Annotated[
        int | None, ID_TEXT, Query(ge=1, le=MAX_ID, description="the plans that apply to this patient")
    ] = None,
) -> list[PlanPublic]:
    """Every plan, or with `patient_id` those that apply to that patient: the clinic-wide ones and its own
    (clinic-wide first, then by name). A patient account gets its own patient's plans only (403 for another's)."""
    if user.role == "patient":
        if user.patient_id is None or patient_id not in (None, user.patient_id):
            raise Forbidden(PATIENT_ONLY_OWN)
        return [plans.to_public(r) for r in plans.list_plans(db, user.patient_id, own_only=True)]
    return [plans.to_public(r) for r in plans.list_plans(db, patient_id)]


@router.post("", response_model=PlanPublic, status_code=status.HTTP_201_CREATED)
def create_plan(data: PlanCreate, user: ClinicianUser, context: ContextDep, db: DbDep) -> PlanPublic:
    """A new plan of a patient (`patient_id`) or of the clinic (`patient_id` null). 422 naming the field for a
    held angle missing or outside a range of motion of the plan, overlapping phases, or a range and threshold set
    both once and per phase; 404 / 409 for a patient unknown or archived."""
    made = plans.to_public(plans.create_plan(db, data, user.username))
    audit(context.settings.data_dir, "plan created", plan_id=made.id, patient_id=made.patient_id, by=user.username,
          old=None, new=made.model_dump(mode="json"))  # fmt: skip
    return made


@router.get("/{plan_id}", response_model=PlanPublic)
def read_plan(plan_id: PlanId, user: CurrentUser, db: DbDep) -> PlanPublic:
    return plans.to_public(_readable(plans.get_plan(db, plan_id), user))


@router.put("/{plan_id}", response_model=PlanPublic)
def replace_plan(plan_id: PlanId, data: PlanUpdate, user: ClinicianUser, context: ContextDep, db: DbDep) -> PlanPublic:
    """Replace the whole plan (checked as a new one). Sessions made from it before keep what they took."""
    before, row = plans.replace_plan(db, plan_id, data, user.username)
    after = plans.to_public(row)
    audit(context.settings.data_dir, "plan updated", plan_id=plan_id, patient_id=after.patient_id, by=user.username,
          old=before.model_dump(mode="json"), new=after.model_dump(mode="json"))  # fmt: skip
    return after


@router.delete("/{plan_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_plan(plan_id: PlanId, user: ClinicianUser, context: ContextDep, db: DbDep) -> None:
    """Delete the plan (204). Sessions made from it keep its id and name, and what they took from it."""
    before = plans.delete_plan(db, plan_id)
    audit(context.settings.data_dir, "plan deleted", plan_id=plan_id, patient_id=before.patient_id,
          by=user.username, old=before.model_dump(mode="json"), new=None)  # fmt: skip
    return None
