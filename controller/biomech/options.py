"""The names of the choices strain-map generation offers, defined once and light to import (no OpenSim), so the
command line, the server's job schema and the generator share them.

- Combine: how a tendon's strain comes from its fascicles' ("max", the default: the most strained fascicle; a
  tendon is at risk where any part of it is; "mean": the tendon's average). controller.biomech.tendon_groups.
- Equilibrium: how the muscle equilibrium is solved ("vectorised", the default: path lengths from OpenSim, the
  Millard equilibrium of a whole slice in numpy; "opensim": Model.equilibrateMuscles per pose).
  controller.biomech.evaluator, controller.biomech.equilibrium.
"""

from __future__ import annotations

from typing import Literal, get_args

Combine = Literal["max", "mean"]
COMBINE_METHODS: tuple[Combine, ...] = get_args(Combine)
DEFAULT_COMBINE: Combine = "max"

Equilibrium = Literal["vectorised", "opensim"]
EQUILIBRIUM_METHODS: tuple[Equilibrium, ...] = get_args(Equilibrium)
DEFAULT_EQUILIBRIUM: Equilibrium = "vectorised"
