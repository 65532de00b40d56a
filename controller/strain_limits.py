"""Plausible tendon strain: the one definition of the bounds of a strain threshold and of a strain map's values,
for the app's thresholds (overall and per tendon, the zone preview), the control process (SessionConfig and its
threshold command) and every strain-map set (controller.maps.StrainMapSet, so imports and uploads too).

THRESHOLD_PERCENT = (0.5, 10.0): a threshold in percent strain, [low, high].
    low 0.5 %: the rotator-cuff tendons are strained 0.2-0.6 % at rest on the reference maps (BATON, the demo
    maps: each AR map's least-strained pose), so a threshold below 0.5 % marks nearly every pose unsafe (93 % of
    the demo grid at 0.5 %); and 0.024 or 0.05 are 2.4 % or 5 % written as fractions, a slip this bound catches.
    high 10 %: the largest strain on the reference maps is 8.4 % (infraspinatus), so a threshold above 10 %
    marks no pose unsafe and the guard would never act; and tendon tissue fails at about 8-10 % strain
    (Wang, "Mechanobiology of tendon", J. Biomech. 39, 2006), past any threshold a clinician would set.
    The thesis's experiments used 2.4 %.
MAP_STRAIN_PERCENT = (-100.0, 100.0): a strain map's value in percent, [low, high]. Strain is (l - l0) / l0 of a
    tendon's slack length l0: below -100 % the tendon would be shorter than nothing, and +100 % (twice its slack
    length) is ten times the strain at which tendon fails. Models give slack tendons negative strain (down to
    -15 % measured on a subject-scaled model) and the reference maps lie in 0..8.4 %; -1e308 or 500 % are a
    broken file, not a shoulder.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field

THRESHOLD_PERCENT = (0.5, 10.0)
MAP_STRAIN_PERCENT = (-100.0, 100.0)

ThresholdPercent = Annotated[
    float,
    Field(
        ge=THRESHOLD_PERCENT[0],
        le=THRESHOLD_PERCENT[1],
        allow_inf_nan=False,
        description=f"strain threshold in percent, {THRESHOLD_PERCENT[0]:g}..{THRESHOLD_PERCENT[1]:g}",
    ),
]


def threshold_problem(value: object) -> str | None:
    """None if `value` is a plausible threshold in percent (a number, not a bool), else what is wrong."""
    lo, hi = THRESHOLD_PERCENT
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return f"a threshold must be a finite number of percent strain in [{lo:g}, {hi:g}], got {value!r}"
    if not lo <= value <= hi:
        return (
            f"a threshold must be in [{lo:g}, {hi:g}] % strain (the clinical range: below {lo:g} % nearly every"
            f" pose is unsafe, above {hi:g} % none is), got {value:g}"
        )
    return None
