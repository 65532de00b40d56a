"""Tendon groups: which muscles of a model make each rotator-cuff tendon, and how their strains combine.

A tendon's strain in percent is combined from the tendon strains of its muscles (OpenSim's
Muscle.getTendonStrain, one per fascicle line of action):
- "max" (default): the most strained line. A tendon is at risk if any part of it is, so a safety map takes
  the worst fascicle. It is also how the published (BATON) maps were made: the generic Thoracoscapular
  model with the maximum over fascicles reproduces them (median |difference| 0.002..0.02 % per tendon),
  with the mean it does not (zone IoU 0.27 instead of 0.8+; docs/biomech.md has the figures).
- "mean": the tendon's average strain (the tendon as a whole); less conservative, kept for comparison.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple, cast

import numpy as np
from numpy.typing import NDArray

from controller.biomech.options import COMBINE_METHODS, DEFAULT_COMBINE, Combine
from controller.errors import BiomechError
from controller.maps import TENDONS

# Muscle names of the Thoracoscapular Shoulder Model (and of the built-in model, which takes them from it).
DEFAULT_GROUPS: dict[str, tuple[str, ...]] = {
    "supraspinatus": ("Supraspinatus_A", "Supraspinatus_P"),
    "infraspinatus": ("Infraspinatus_I", "Infraspinatus_S"),
    "subscapularis": ("Subscapularis_S", "Subscapularis_M", "Subscapularis_I"),
    "teres_minor": ("TeresMinor",),
}


class TendonGroups(NamedTuple):
    """tendons -> muscle names (each non-empty, from TENDONS), and the combine method."""

    groups: Mapping[str, tuple[str, ...]]
    combine: Combine = DEFAULT_COMBINE

    @classmethod
    def create(cls, groups: Mapping[str, Sequence[str]] | None = None, combine: str = DEFAULT_COMBINE) -> TendonGroups:
        """Validated groups (None: DEFAULT_GROUPS); BiomechError naming the problem."""
        raw = DEFAULT_GROUPS if groups is None else groups
        if combine not in COMBINE_METHODS:
            raise BiomechError(f"unknown combine method {combine!r}; available: {list(COMBINE_METHODS)}")
        unknown = [t for t in raw if t not in TENDONS]
        if unknown or not raw:
            raise BiomechError(f"unknown or no tendon(s) {unknown}; known tendons: {list(TENDONS)}")
        out: dict[str, tuple[str, ...]] = {}
        for t in TENDONS:
            if t in raw:
                if isinstance(raw[t], str) or not raw[t]:
                    raise BiomechError(f"tendon {t!r} needs a non-empty list of muscle names, got {raw[t]!r}")
                out[t] = tuple(raw[t])
        return cls(out, cast(Combine, combine))

    @property
    def tendons(self) -> tuple[str, ...]:
        return tuple(self.groups)

    @property
    def muscles(self) -> tuple[str, ...]:
        """Every muscle used, in group order, each once."""
        return tuple(dict.fromkeys(m for ms in self.groups.values() for m in ms))

    def check_muscles(self, available: Sequence[str]) -> None:
        """BiomechError if a grouped muscle is not in `available` (the model's muscles), listing them."""
        missing = [m for m in self.muscles if m not in available]
        if missing:
            raise BiomechError(f"muscle(s) {missing} not in the model; its muscles: {sorted(available)}")

    def combine_strains(self, per_muscle: NDArray[np.float64]) -> NDArray[np.float64]:
        """(..., n_muscles) strains in the order of `muscles` -> (..., n_tendons), percent."""
        fn = np.mean if self.combine == "mean" else np.max
        return np.stack([fn(per_muscle[..., idx], axis=-1) for idx in self._indices], axis=-1)

    @property
    def _indices(self) -> list[list[int]]:
        index = {m: k for k, m in enumerate(self.muscles)}
        return [[index[m] for m in ms] for ms in self.groups.values()]
