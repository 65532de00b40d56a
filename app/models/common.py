"""Types shared by several resources."""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import AfterValidator, Field, StringConstraints

Role = Literal["clinician", "patient", "service"]
ROLES: tuple[Role, ...] = get_args(Role)

StrainPercent = Annotated[float, Field(gt=0.0, le=100.0, allow_inf_nan=False, description="strain in percent")]
Finite = Annotated[float, Field(allow_inf_nan=False)]


def printable_text(value: str) -> str:
    """`value` if it has no control character (tabs, line breaks, NUL): ValueError otherwise."""
    if any(ord(c) < 32 or 127 <= ord(c) < 160 for c in value):
        raise ValueError("must not contain control characters (tabs, line breaks, NUL)")
    return value


# A name a person reads in a list: leading and trailing spaces removed, then 1..200 characters, none a control
# character (a name of only spaces, or with a NUL, showed as a blank row in the dashboard)
DisplayName = Annotated[
    str, StringConstraints(strip_whitespace=True, min_length=1, max_length=200), AfterValidator(printable_text)
]
