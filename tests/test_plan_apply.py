"""The phase a session from a plan takes (app.store.plan_apply), without a server: weeks from the profile's surgery
date, the request's week winning over it, the first phase when neither is known, and the refusals (a week in no
phase, a surgery ahead); the range narrowed to the patient's."""

from __future__ import annotations

from datetime import date, timedelta

import pytest

from app.core.errors import InvalidInput
from app.models.patient import RangeOfMotion
from app.models.plans import PlanPublic
from app.store.plan_apply import choose_phase, narrowed, weeks_since

TODAY = date(2026, 12, 15)
ROM = {"ar_deg": {"low": -30, "high": 30}, "pe_deg": {"low": 0, "high": 120}, "se_deg": {"low": 10, "high": 90}}
PLAN = PlanPublic.model_validate(
    {
        "id": 7, "name": "Repair", "duration_s": 60.0, "created_by": "c", "created_at": "2026-12-01T00:00:00Z",
        "updated_by": "c", "updated_at": "2026-12-01T00:00:00Z",
        "phases": [
            {"label": "protection", "from_week": 0, "to_week": 5, "threshold": {"overall_percent": 1.5},
             "range_of_motion": ROM},
            {"label": "active", "from_week": 8, "to_week": 11, "threshold": {"overall_percent": 2.8},
             "range_of_motion": ROM},
        ],
    }
)  # fmt: skip


@pytest.mark.parametrize(("days", "week"), [(0, 0), (6, 0), (7, 1), (13, 1), (56, 8), (-1, -1), (-8, -2)])
def test_weeks_since_the_surgery_are_whole_weeks(days: int, week: int) -> None:
    assert weeks_since(TODAY - timedelta(days=days), TODAY) == week


def test_the_surgery_date_picks_the_phase() -> None:
    phase, applied = choose_phase(PLAN, None, TODAY - timedelta(weeks=9, days=3), TODAY)
    assert phase is not None and phase.label == "active" and phase.threshold.overall_percent == 2.8
    assert (applied.week, applied.week_source) == (9, "surgery_date") and "surgery on 2026-10-10" in applied.note


def test_the_requested_week_wins_over_the_surgery_date() -> None:
    phase, applied = choose_phase(PLAN, 2, TODAY - timedelta(weeks=9), TODAY)
    assert phase is not None and phase.label == "protection" and applied.week_source == "request"


def test_without_a_surgery_date_or_a_week_the_first_phase_applies_and_says_so() -> None:
    phase, applied = choose_phase(PLAN, None, None, TODAY)
    assert phase is not None and phase.label == "protection"
    assert applied.week_source == "first_phase" and "no surgery date" in applied.note


@pytest.mark.parametrize(("week", "surgery"), [(6, None), (12, None), (None, TODAY - timedelta(weeks=7))])
def test_a_week_in_no_phase_is_refused_naming_the_phases(week: int | None, surgery: date | None) -> None:
    with pytest.raises(InvalidInput) as caught:
        choose_phase(PLAN, week, surgery, TODAY)
    assert caught.value.field == "body.week_after_surgery"
    assert "weeks 0..5 (protection), weeks 8..11 (active)" in caught.value.message


def test_a_surgery_ahead_is_refused() -> None:
    with pytest.raises(InvalidInput) as caught:
        choose_phase(PLAN, None, TODAY + timedelta(days=3), TODAY)
    assert caught.value.field == "body.week_after_surgery" and "ahead of today" in caught.value.message


def test_a_plan_without_phases_uses_no_week() -> None:
    plain = PLAN.model_copy(update={"phases": []})
    phase, applied = choose_phase(plain, 4, None, TODAY)
    assert phase is None and applied.week is None and "not used" in applied.note


def test_the_range_is_the_overlap_of_the_patients_and_the_plans() -> None:
    patient = RangeOfMotion.model_validate({**ROM, "ar_deg": {"low": -10, "high": 60}})
    plan = RangeOfMotion.model_validate({**ROM, "pe_deg": {"low": 20, "high": 150}})
    both = narrowed(patient, plan, 7)
    assert (both.ar_deg.low, both.ar_deg.high, both.pe_deg.low, both.pe_deg.high) == (-10, 30, 20, 120)
    apart = RangeOfMotion.model_validate({**ROM, "ar_deg": {"low": -60, "high": -20}})
    with pytest.raises(InvalidInput, match="do not overlap") as caught:
        narrowed(patient, apart, 7)
    assert caught.value.field == "body.plan_id"
