"""A session from a therapy plan: the plan's fields under the request's, the phase of the patient's week after
surgery, and the session's range of motion.

A plan gives the mode with its held angles, the stiffness, duration_s, the threshold (its own or its phase's) and
the range of motion (its own or its phase's). A field given in the request wins over the plan's: `mode` (then the
held angles are the request's only: they belong to the mode), a held angle alone (kept with the plan's mode), each
stiffness value, `duration_s`, `threshold`. The range of motion is never wider than the patient's own: the session
takes, per angle, the overlap of the patient's range and the plan's (a 422 on plan_id if they do not overlap).

The week that picks the phase: the request's `week_after_surgery`, else the whole weeks since the profile's
surgery date to `today` (the caller's: the clinic's calendar day), else the first phase, and the session's
`plan.note` says which.
"""

from __future__ import annotations

from datetime import date
from typing import Any, NamedTuple

from pydantic import ValidationError

from app.core.errors import InvalidInput, plain_message
from app.models.patient import AngleRange, RangeOfMotion
from app.models.plan_phase import PlanApplied, PlanPhase, WeekSource
from app.models.plans import PlanPublic
from app.models.sessions import SessionCreate

HELD = ("mode_ar_deg", "mode_pe_deg", "mode_se_deg")


class PlanSession(NamedTuple):
    request: SessionCreate  # the request with the plan's fields where it gave none
    # the plan's (or its phase's) range narrowed to the patient's; None: the plan sets no range
    range_of_motion: RangeOfMotion | None
    applied: PlanApplied  # what the session keeps of its plan


def weeks_since(surgery: date, today: date) -> int:
    """Whole weeks from the surgery date to today (0 in its first seven days; negative before it)."""
    return (today - surgery).days // 7


def choose_phase(
    plan: PlanPublic, requested_week: int | None, surgery: date | None, today: date
) -> tuple[PlanPhase | None, PlanApplied]:
    """The phase for the week (None for a plan without phases) and the record of the choice. InvalidInput on
    week_after_surgery when no phase covers the week."""

    def applied(week: int | None, source: WeekSource | None, phase: PlanPhase | None, note: str) -> PlanApplied:
        return PlanApplied(plan_id=plan.id, name=plan.name, week=week, week_source=source, phase=phase, note=note)

    if not plan.phases:
        note = "the plan has no phases" + (": the week after surgery is not used" if requested_week is not None else "")
        return None, applied(None, None, None, note)
    source: WeekSource
    if requested_week is not None:
        week, source, how = requested_week, "request", f"week {requested_week} after surgery, as the request gave"
    elif surgery is not None:
        week, source = weeks_since(surgery, today), "surgery_date"
        how = f"week {week} after the surgery on {surgery.isoformat()}"
        if week < 0:
            raise InvalidInput(
                f"week_after_surgery: the surgery is on {surgery.isoformat()}, ahead of today ({today.isoformat()}):"
                f" plan {plan.id}'s phases count weeks after it; give the week to use",
                field="body.week_after_surgery",
            )
    else:
        first = plan.phases[0]
        note = (
            f"the profile has no surgery date and the request gave no week: the first phase ({first.weeks_text()})"
            " applies"
        )
        return first, applied(first.from_week, "first_phase", first, note)
    phase = next((p for p in plan.phases if p.from_week <= week <= p.to_week), None)
    if phase is None:
        covered = ", ".join(p.weeks_text() for p in plan.phases)
        raise InvalidInput(
            f"week_after_surgery: {how}, but plan {plan.id} ({plan.name}) has no phase for it (its phases: {covered});"
            " give another week, or add a phase to the plan",
            field="body.week_after_surgery",
        )
    return phase, applied(week, source, phase, f"{how}: {phase.weeks_text()}")


def narrowed(patient: RangeOfMotion, plan: RangeOfMotion, plan_id: int) -> RangeOfMotion:
    """Per angle, the overlap of the patient's range and the plan's; InvalidInput on plan_id if one is empty."""
    ranges: dict[str, AngleRange] = {}
    for name in RangeOfMotion.model_fields:
        mine, theirs = getattr(patient, name), getattr(plan, name)
        low, high = max(mine.low, theirs.low), min(mine.high, theirs.high)
        if not low < high:
            angle = name[:2].upper()
            raise InvalidInput(
                f"plan_id: plan {plan_id}'s {angle} range ({theirs.low:g}..{theirs.high:g}°) and the patient's"
                f" ({mine.low:g}..{mine.high:g}°) do not overlap: no {angle} is allowed by both",
                field="body.plan_id",
            )
        ranges[name] = AngleRange(low=low, high=high)
    return RangeOfMotion(**ranges)


def _plan_fields(plan: PlanPublic, given: dict[str, Any], phase: PlanPhase | None) -> dict[str, Any]:
    """The session fields the plan gives where the request (`given`: the fields it set) gave none."""
    out: dict[str, Any] = {}
    if "mode" not in given:
        out["mode"] = plan.mode
        out |= {k: getattr(plan, k) for k in HELD if k not in given and getattr(plan, k) is not None}
    out["stiffness"] = plan.stiffness.model_dump(exclude_none=True) | given.get("stiffness", {})
    if "duration_s" not in given:
        out["duration_s"] = plan.duration_s
    threshold = phase.threshold if phase is not None else plan.threshold
    if "threshold" not in given and threshold is not None:
        out["threshold"] = threshold.model_dump()
    return out


def apply_plan(
    plan: PlanPublic, data: SessionCreate, patient_rom: RangeOfMotion, surgery: date | None, today: date
) -> PlanSession:
    """The session request from `plan` and `data` (data.plan_id is plan.id), for a patient with `patient_rom` and
    the surgery date `surgery` (None: none in the profile). InvalidInput naming the field."""
    if plan.patient_id is not None and plan.patient_id != data.patient_id:
        raise InvalidInput(
            f"plan_id: plan {plan.id} ({plan.name}) is patient {plan.patient_id}'s, not patient {data.patient_id}'s",
            field="body.plan_id",
        )
    phase, applied = choose_phase(plan, data.week_after_surgery, surgery, today)
    given = data.model_dump(mode="json", exclude_unset=True)
    try:
        request = SessionCreate.model_validate(given | _plan_fields(plan, given, phase))
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(map(str, err["loc"])) or "plan_id"
        raise InvalidInput(
            f"{field}: with plan {plan.id}: {plain_message(str(err['msg']))}", field=f"body.{field}"
        ) from exc
    plan_rom = phase.range_of_motion if phase is not None else plan.range_of_motion
    rom = None if plan_rom is None else narrowed(patient_rom, plan_rom, plan.id)
    return PlanSession(request, rom, applied)
