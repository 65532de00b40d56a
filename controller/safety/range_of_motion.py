"""RangeOfMotion: the shoulder angles a patient may reach, (low, high) in degrees per angle.

The safe reference stays inside it (controller.safety.field); the session configuration and the app's patient
profile take it from here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from controller.errors import ZoneError


class RangeOfMotion(NamedTuple):
    """Allowed shoulder angles, (low, high) in degrees each. Defaults: the thesis's feasible ranges."""

    ar: tuple[float, float] = (-90.0, 90.0)
    pe: tuple[float, float] = (-20.0, 160.0)
    se: tuple[float, float] = (0.0, 144.0)

    def checked(self) -> RangeOfMotion:
        for name, (lo, hi) in zip(self._fields, self, strict=True):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ZoneError(f"range of motion {name} must be finite (low, high) with low < high, got {lo, hi}")
        return RangeOfMotion(*(tuple(map(float, r)) for r in self))  # type: ignore[arg-type]
