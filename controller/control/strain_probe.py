"""StrainProbe: the strain of every tendon at one pose, fast enough for every control tick.

Trilinear interpolation on the map grid, clamped at its edges, like StrainMapSet.strain_at (which uses SciPy's
RegularGridInterpolator, about 75 us per call: its setup dominates for one point). Written by hand for the
tick: one 2x2x2 block of the strain array and eight weights, about 6 us. tests/test_control_units.py
(test_strain_probe_matches_the_map_interpolation) checks it against StrainMapSet.strain_at.
"""

from __future__ import annotations

import math

import numpy as np

from controller.maps import StrainMapSet


class StrainProbe:
    """Per-tendon strain (%) at alpha = [AR, PE, SE] (degrees) on the grid of `maps`."""

    def __init__(self, maps: StrainMapSet) -> None:
        self.tendons = maps.tendons
        self._strain = np.ascontiguousarray(maps.strain)  # (n_ar, n_pe, n_se, n_tendons)
        self._axes = [(float(ax[0]), float(ax[1] - ax[0]), len(ax)) for ax in (maps.ar, maps.pe, maps.se)]

    def _cell(self, value: float, axis: int) -> tuple[int, float]:
        start, step, n = self._axes[axis]
        x = min(max((value - start) / step, 0.0), n - 1.0)
        i = min(math.floor(x), n - 2)
        return i, x - i

    def at(self, alpha_deg: tuple[float, float, float] | np.ndarray) -> np.ndarray:
        """(n_tendons,) strain in percent at alpha (clamped to the grid)."""
        (i, u), (j, v), (k, w) = (self._cell(float(a), axis) for axis, a in enumerate(alpha_deg))
        block = self._strain[i : i + 2, j : j + 2, k : k + 2]  # (2, 2, 2, n_tendons)
        block = block[0] * (1.0 - u) + block[1] * u  # (2, 2, n)
        block = block[0] * (1.0 - v) + block[1] * v  # (2, n)
        return block[0] * (1.0 - w) + block[1] * w
