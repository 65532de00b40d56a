"""Types shared by several resources."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from controller.maps import TENDONS

Tendon = Literal["supraspinatus", "infraspinatus", "subscapularis", "teres_minor"]
assert set(TENDONS) == set(Tendon.__args__)  # type: ignore[attr-defined]  # one list of tendons

Role = Literal["clinician", "patient", "service"]
ROLES: tuple[str, ...] = Role.__args__  # type: ignore[attr-defined]

StrainPercent = Annotated[float, Field(gt=0.0, le=100.0, allow_inf_nan=False, description="strain in percent")]
Finite = Annotated[float, Field(allow_inf_nan=False)]
