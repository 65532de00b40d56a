"""What a therapy plan must satisfy beyond its schema (each failure an InvalidInput naming the field, a 422): the
held angles its mode needs, given and inside every range of motion the plan sets (its own or each phase's),
the range and threshold set once or per phase (not both), and phases that do not overlap. Degrees, weeks."""

from __future__ import annotations

from itertools import pairwise

from app.core.errors import InvalidInput
from app.models.plans import PlanBase
from app.store.session_checks import check_held_angles
from controller.control.modes import HELD_ANGLES

ANGLE_WORDS = {"ar": "axial rotation (AR)", "pe": "plane of elevation (PE)", "se": "shoulder elevation (SE)"}


def check_plan(plan: PlanBase) -> None:
    """InvalidInput (field named) for the first rule `plan` breaks."""
    _check_held_given(plan)
    _check_set_once(plan)
    _check_phases_apart(plan)
    ranges = [(p.range_of_motion, f"phase {p.weeks_text()}") for p in plan.phases]
    if plan.range_of_motion is not None:
        ranges.append((plan.range_of_motion, "the plan"))
    for rom, whose in ranges:
        check_held_angles(plan, rom, f"the range of motion of {whose}")


def _check_held_given(plan: PlanBase) -> None:
    for angle in HELD_ANGLES.get(plan.mode, ()):
        if getattr(plan, f"mode_{angle}_deg") is None:
            raise InvalidInput(
                f"mode_{angle}_deg: the mode {plan.mode} holds the {ANGLE_WORDS[angle]}: give the angle to hold",
                field=f"body.mode_{angle}_deg",
            )


def _check_set_once(plan: PlanBase) -> None:
    if plan.phases and (plan.threshold is not None or plan.range_of_motion is not None):
        both = "threshold" if plan.threshold is not None else "range_of_motion"
        raise InvalidInput(
            f"phases: a plan with phases takes its range of motion and threshold from each phase; leave the plan's"
            f" own {both.replace('_', ' ')} empty (or remove the phases)",
            field="body.phases",
        )


def _check_phases_apart(plan: PlanBase) -> None:
    ordered = sorted(plan.phases, key=lambda p: p.from_week)
    for before, after in pairwise(ordered):
        if after.from_week <= before.to_week:
            raise InvalidInput(
                f"phases: {after.weeks_text()} overlaps {before.weeks_text()}: every week after surgery belongs to"
                " one phase at most",
                field="body.phases",
            )
