"""Types shared by several resources."""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import Field

Role = Literal["clinician", "patient", "service"]
ROLES: tuple[Role, ...] = get_args(Role)

StrainPercent = Annotated[float, Field(gt=0.0, le=100.0, allow_inf_nan=False, description="strain in percent")]
Finite = Annotated[float, Field(allow_inf_nan=False)]
