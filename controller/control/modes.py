"""Exercise modes (thesis III.B-D): which shoulder angles the patient moves, and which the robot holds.

- free: all three free; the safety field guides (exp 3).
- fixed_ar: AR held at `ar_deg` by stiffness; PE and SE free and guided on the map at ar_deg (exp 1).
- fixed_position: PE and SE held at `pe_deg`, `se_deg` (their reference moved by the zones where that pose is
  unsafe on a map); AR free (exp 2).
- transparent: no guidance at all (shoulder registration, controller.registration): the guiding offset stays
  zero, so the impedance wrench is zero and the robot only carries the arm's weight, as it does in the other
  modes whenever the pose is safe; the unsafe flag is still computed and shown. The hold (pause, safe state)
  is the same as in every mode.
Apart from transparent, a mode only changes the pose the safety field is asked about: the actual angles with
the held ones at their set values. The field's reference then holds them there (by the impedance stiffness, low
while safe, high while unsafe) and guides the free ones. Angles in degrees.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple, get_args

import numpy as np

from controller.errors import ControllerError

ModeName = Literal["free", "fixed_ar", "fixed_position", "transparent"]
# the angles each mode holds at a set value ("ar", "pe", "se"); the other modes hold none
HELD_ANGLES: dict[str, tuple[str, ...]] = {"fixed_ar": ("ar",), "fixed_position": ("pe", "se")}
MODES: tuple[ModeName, ...] = get_args(ModeName)


class ModeError(ControllerError, ValueError):
    """An exercise mode is unknown or lacks its held angles."""


class ExerciseMode(NamedTuple):
    """kind: one of MODES. ar_deg for fixed_ar; pe_deg and se_deg for fixed_position."""

    kind: str = "free"
    ar_deg: float | None = None
    pe_deg: float | None = None
    se_deg: float | None = None

    def checked(self) -> ExerciseMode:
        if self.kind not in MODES:
            raise ModeError(f"unknown exercise mode {self.kind!r}; available: {list(MODES)}")
        for name in (f"{angle}_deg" for angle in HELD_ANGLES.get(self.kind, ())):
            value = getattr(self, name)
            if value is None or not math.isfinite(value):
                raise ModeError(f"mode {self.kind} needs a finite {name}, got {value!r}")
        return self

    @property
    def guides(self) -> bool:
        """False for transparent: the control law never guides (its guiding offset stays zero)."""
        return self.kind != "transparent"

    def safety_input(self, alpha_deg: np.ndarray) -> np.ndarray:
        """The pose whose safety is checked: the actual one with the held angles at their set values."""
        a = np.array(alpha_deg, dtype=float)
        if self.kind == "fixed_ar":
            a[0] = float(self.ar_deg)  # type: ignore[arg-type]
        elif self.kind == "fixed_position":
            a[1], a[2] = float(self.pe_deg), float(self.se_deg)  # type: ignore[arg-type]
        return a
