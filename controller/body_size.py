"""A patient's body size: the one definition of its bounds, for the app's patient profile, the control process
(PatientPlacement), the arm model (controller.arm) and the strain-map scaling
(controller.biomech.scaling).

UPPER_ARM_LENGTH_M: shoulder (glenohumeral) centre to elbow, (low, high) in m.
BODY_MASS_KG: body mass, (low, high) in kg.
UpperArmLength, BodyMass: the same bounds as pydantic field types. `within` checks a value in plain Python.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field

UPPER_ARM_LENGTH_M = (0.15, 0.5)
BODY_MASS_KG = (25.0, 250.0)

UpperArmLength = Annotated[
    float,
    Field(
        ge=UPPER_ARM_LENGTH_M[0],
        le=UPPER_ARM_LENGTH_M[1],
        allow_inf_nan=False,
        description=f"shoulder centre to elbow in m, {UPPER_ARM_LENGTH_M[0]:g}..{UPPER_ARM_LENGTH_M[1]:g}",
    ),
]
BodyMass = Annotated[
    float,
    Field(
        ge=BODY_MASS_KG[0],
        le=BODY_MASS_KG[1],
        allow_inf_nan=False,
        description=f"body mass in kg, {BODY_MASS_KG[0]:g}..{BODY_MASS_KG[1]:g}",
    ),
]


def within(value: float, bounds: tuple[float, float]) -> bool:
    """Whether value is a finite number in [low, high]."""
    return math.isfinite(value) and bounds[0] <= value <= bounds[1]
