"""The clinic's identifiers and clinical facts of a patient: record number, date of birth, diagnosis, surgery
date, responsible clinician; and the patient list's query (search, sort, archived, clinician).

Dates are calendar dates (no time of day, no time zone). "Today" is the latest date anywhere on Earth (UTC+14),
so a date that is today in the clinic is never refused as "in the future", wherever the clinic is.
"""

from __future__ import annotations

from datetime import UTC, date, datetime, timedelta
from typing import Annotated, Literal, get_args

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, StringConstraints

from app.models.common import printable_text

MAX_AGE_YEARS = 120  # a date of birth further back is a typing error (the oldest person on record lived 122 years)
SURGERY_AHEAD_DAYS = 366  # a surgery may be planned up to a year ahead
RECORD_NUMBER_CHARS = 40  # hospital record numbers (MRN) are 6..20 characters; room for a prefix
DIAGNOSIS_CHARS = 300
SEARCH_CHARS = 100


def latest_today() -> date:
    """The latest calendar date anywhere on Earth now (UTC+14)."""
    return (datetime.now(UTC) + timedelta(hours=14)).date()


def _earliest_plausible() -> date:
    today = latest_today()
    return today.replace(year=today.year - MAX_AGE_YEARS, day=min(today.day, 28))


def _date_of_birth(value: date) -> date:
    if value > latest_today():
        raise ValueError(f"is in the future ({value.isoformat()})")
    if value < _earliest_plausible():
        raise ValueError(f"{value.isoformat()} is more than {MAX_AGE_YEARS} years ago: check the year")
    return value


def _surgery_date(value: date) -> date:
    if value > latest_today() + timedelta(days=SURGERY_AHEAD_DAYS):
        raise ValueError(f"{value.isoformat()} is more than a year ahead: check the year")
    if value < _earliest_plausible():
        raise ValueError(f"{value.isoformat()} is more than {MAX_AGE_YEARS} years ago: check the year")
    return value


# The hospital's record number: trimmed, 1..40 characters, no control characters; unique in the clinic
# (compared without case: "mrn-1" and "MRN-1" are one patient), checked by the store (409 on a duplicate).
RecordNumber = Annotated[
    str,
    StringConstraints(strip_whitespace=True, min_length=1, max_length=RECORD_NUMBER_CHARS),
    AfterValidator(printable_text),
]
DateOfBirth = Annotated[date, AfterValidator(_date_of_birth)]
SurgeryDate = Annotated[date, AfterValidator(_surgery_date)]
# Free text (e.g. "full-thickness supraspinatus tear, arthroscopic repair", or an ICD-10 code): trimmed, at most
# 300 characters on one line. Not a fixed list: tears, repairs and protocols vary too much for one to fit every
# clinic, and nothing in the control law reads it; it is for the people who read the list, and for search.
Diagnosis = Annotated[
    str, StringConstraints(strip_whitespace=True, max_length=DIAGNOSIS_CHARS), AfterValidator(printable_text)
]


PatientSort = Literal["id", "name", "-name", "surgery_date", "-surgery_date", "last_session", "-last_session"]
PATIENT_SORTS: tuple[PatientSort, ...] = get_args(PatientSort)
ArchivedFilter = Literal["exclude", "include", "only"]
ARCHIVED_FILTERS: tuple[ArchivedFilter, ...] = get_args(ArchivedFilter)


class PatientListQuery(BaseModel):
    """GET /api/patients: which patients, in which order. A leading "-" sorts descending; patients without the
    sort's value (no surgery date, no session yet) come last either way, then by id."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    search: str = Field(default="", max_length=SEARCH_CHARS, description="part of the name or record number")
    sort: PatientSort = "id"
    archived: ArchivedFilter = "exclude"
    clinician_id: int | None = Field(default=None, ge=1, description="only this responsible clinician's")
