"""StrainMapSet: rotator-cuff tendon strain on a regular grid of shoulder poses.

A set holds strain[ar, pe, se, tendon] in percent for every pose alpha = [AR, PE, SE] in degrees on a
uniform grid (one 2-D PE x SE map per AR value), with the conditions it was computed for (StrainMapMeta).

Contract: a constructed set is valid (uniform strictly increasing axes, known unique tendons, finite strain
of the right shape within the physical range controller.strain_limits.MAP_STRAIN_PERCENT at every valid pose)
and immutable (read-only copies of the inputs). `valid` marks the poses that could be computed; at an invalid
pose the stored strain is a conservative placeholder (each tendon's maximum over the valid poses), and
controller.zones.unsafe_mask counts the pose as unsafe. Every deliberate error is a StrainMapError saying what
is wrong and what would be valid.

Files: save()/load() use the one versioned format of controller.maps.file; from_baton() imports the
BATON reference maps (controller.maps.baton).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from functools import cached_property
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import RegularGridInterpolator

from controller.errors import StrainMapError
from controller.maps.baton import BATON_AXES, BATON_MODEL, read_baton
from controller.maps.file import FloatArray, read_strainmap_file, write_strainmap_file
from controller.maps.meta import StrainMapMeta
from controller.maps.tendons import TENDONS
from controller.strain_limits import MAP_STRAIN_PERCENT


def save_levels(path: str | os.PathLike[str], sets: Sequence[StrainMapSet]) -> None:
    """Write sets (same grid and tendons, one per activation level) as one strain-map file, atomically."""
    if not sets:
        raise StrainMapError("no strain-map sets to save")
    first = sets[0]
    for s in sets[1:]:
        same = all(np.array_equal(getattr(s, a), getattr(first, a)) for a in ("ar", "pe", "se"))
        if not same or s.tendons != first.tendons:
            raise StrainMapError("levels of one file must share the grid and the tendons")
    levels = [s.meta.activation for s in sets]
    if len(set(levels)) != len(levels):
        raise StrainMapError(f"levels of one file need distinct activations, got {levels}")
    header = {"tendons": list(first.tendons), "meta": [s.meta.model_dump(mode="json") for s in sets]}
    arrays = {
        "ar": first.ar,
        "pe": first.pe,
        "se": first.se,
        "strain": np.stack([s.strain for s in sets]),
        "valid": np.stack([s.valid for s in sets]),
    }
    write_strainmap_file(path, arrays, header)


def _axis(name: str, values: ArrayLike) -> FloatArray:
    """A read-only float64 copy of a uniform, strictly increasing axis in degrees."""
    try:
        ax = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise StrainMapError(f"{name} must be a 1-D array of numbers (degrees): {e}") from e
    if ax.ndim != 1 or ax.size < 2:
        raise StrainMapError(f"{name} must be 1-D with at least 2 points, got shape {ax.shape}")
    if not np.all(np.isfinite(ax)):
        raise StrainMapError(f"{name} has non-finite values; axes must be finite degrees")
    steps = np.diff(ax)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise StrainMapError(
            f"{name} is not strictly increasing: {name}[{i}]={ax[i]:g}, {name}[{i + 1}]={ax[i + 1]:g} deg"
        )
    if not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
        raise StrainMapError(
            f"{name} is not uniform: steps range {steps.min():g}..{steps.max():g} deg; a uniform step is required"
        )
    ax.flags.writeable = False
    return ax


def _tendon_names(tendons: Sequence[str]) -> tuple[str, ...]:
    if isinstance(tendons, str):
        raise StrainMapError(f"tendons must be a sequence of names, not the string {tendons!r}")
    names = tuple(tendons)
    if not names:
        raise StrainMapError(f"tendons is empty; give one or more of {TENDONS}")
    unknown = [t for t in names if t not in TENDONS]
    if unknown:
        raise StrainMapError(f"unknown tendon(s) {unknown}; known tendons: {TENDONS}")
    if len(set(names)) != len(names):
        dupes = sorted({t for t in names if names.count(t) > 1})
        raise StrainMapError(f"duplicate tendon(s) {dupes} in {names}; each tendon may appear once")
    return names


class StrainMapSet:
    """Strain in percent on a uniform grid of shoulder poses (degrees), per tendon.

    ar, pe, se: (n_ar,), (n_pe,), (n_se,) axes in degrees, uniform, strictly increasing, >= 2 points.
    tendons: names from TENDONS, unique, in the order of the last strain axis.
    strain: (n_ar, n_pe, n_se, n_tendons) float64 in percent, finite where valid. meta: StrainMapMeta.
    valid: (n_ar, n_pe, n_se) bool, False where the pose could not be computed (default: all valid).
    """

    def __init__(
        self,
        ar: ArrayLike,
        pe: ArrayLike,
        se: ArrayLike,
        tendons: Sequence[str],
        strain: ArrayLike,
        meta: StrainMapMeta,
        valid: ArrayLike | None = None,
    ) -> None:
        self.ar, self.pe, self.se = _axis("ar", ar), _axis("pe", pe), _axis("se", se)
        self.tendons = _tendon_names(tendons)
        if not isinstance(meta, StrainMapMeta):
            raise StrainMapError(f"meta must be a StrainMapMeta, got {type(meta).__name__}")
        self.meta = meta
        try:
            s = np.array(strain, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise StrainMapError(f"strain must be an array of numbers (percent): {e}") from e
        expected = (self.ar.size, self.pe.size, self.se.size, len(self.tendons))
        if s.shape != expected:
            raise StrainMapError(f"strain has shape {s.shape} but the axes and tendons give {expected}")
        v = np.ones(expected[:3], dtype=bool) if valid is None else np.array(valid, dtype=bool)
        if v.shape != expected[:3]:
            raise StrainMapError(f"valid has shape {v.shape} but the axes give {expected[:3]}")
        bad = ~np.isfinite(s) & v[..., None]
        if bad.any():
            i, j, k, t = np.argwhere(bad)[0]
            raise StrainMapError(
                f"strain has {int(bad.sum())} non-finite values, first at ar={self.ar[i]:g},"
                f" pe={self.pe[j]:g}, se={self.se[k]:g}, tendon={self.tendons[t]}; strain must be finite"
                " (mark poses that could not be computed in `valid`)"
            )
        lo, hi = MAP_STRAIN_PERCENT
        absurd = ((s < lo) | (s > hi)) & v[..., None]
        if absurd.any():
            i, j, k, t = np.argwhere(absurd)[0]
            raise StrainMapError(
                f"strain has {int(absurd.sum())} values outside the physical range [{lo:g}, {hi:g}] %, first"
                f" {s[i, j, k, t]:.6g} % at ar={self.ar[i]:g}, pe={self.pe[j]:g}, se={self.se[k]:g},"
                f" tendon={self.tendons[t]}; tendon strain is in percent of the slack length (reference maps: 0..8.4 %)"
            )
        if not v.all():  # conservative placeholder: each tendon's maximum over the valid poses
            s[~v] = s[v].max(axis=0) if v.any() else 0.0
        s.flags.writeable = False
        v.flags.writeable = False
        self.strain = s
        self.valid = v

    @property
    def n_invalid(self) -> int:
        """Number of poses that could not be computed."""
        return int(self.valid.size - np.count_nonzero(self.valid))

    @property
    def ar_step(self) -> float:
        """AR grid step in degrees."""
        return float((self.ar[-1] - self.ar[0]) / (self.ar.size - 1))

    @property
    def pe_step(self) -> float:
        """PE grid step in degrees."""
        return float((self.pe[-1] - self.pe[0]) / (self.pe.size - 1))

    @property
    def se_step(self) -> float:
        """SE grid step in degrees."""
        return float((self.se[-1] - self.se[0]) / (self.se.size - 1))

    def __repr__(self) -> str:
        axes = ", ".join(
            f"{n}={a[0]:g}..{a[-1]:g}/{s:g} ({a.size})"
            for n, a, s in (
                ("ar", self.ar, self.ar_step),
                ("pe", self.pe, self.pe_step),
                ("se", self.se, self.se_step),
            )
        )
        return (
            f"StrainMapSet({axes}, tendons={self.tendons},"
            f" strain={self.strain.min():.2f}..{self.strain.max():.2f} %,"
            f" source={self.meta.source!r}, activation={self.meta.activation:g})"
        )

    def tendon_indices(self, tendons: Sequence[str] | None = None) -> list[int]:
        """Indices into the last strain axis of the given tendons (None: all)."""
        if tendons is None:
            return list(range(len(self.tendons)))
        if isinstance(tendons, str):
            tendons = (tendons,)
        missing = [t for t in tendons if t not in self.tendons]
        if missing or not tendons:
            what = f"tendon(s) {missing} not in this set" if missing else "no tendons given"
            raise StrainMapError(f"{what}; available: {self.tendons}")
        return [self.tendons.index(t) for t in tendons]

    def combined(self, tendons: Sequence[str] | None = None) -> FloatArray:
        """(n_ar, n_pe, n_se) max strain in percent over all tendons (the thesis's view) or a subset."""
        return self.strain[..., self.tendon_indices(tendons)].max(axis=-1)

    @cached_property
    def _interpolator(self) -> RegularGridInterpolator:
        # scipy's RegularGridInterpolator (shares the read-only strain, no copy). Measured on the BATON
        # grid: strain_at ~75 us per single pose (RGI itself ~65 us) against ~18 us for a hand-written
        # uniform-grid trilinear; 1000 poses in ~0.4 ms. This is for display and paths (30 fps), not the
        # control tick, so the library wins on upkeep.
        return RegularGridInterpolator((self.ar, self.pe, self.se), self.strain, method="linear")

    def strain_at(self, alpha_deg: ArrayLike) -> FloatArray:
        """Trilinearly interpolated strain in percent at pose(s) alpha = [AR, PE, SE] in degrees.

        (3,) -> (n_tendons,); (n, 3) -> (n, n_tendons). Poses outside the grid are clamped to its edges.
        """
        a = np.asarray(alpha_deg, dtype=np.float64)
        if a.shape[-1:] != (3,) or a.ndim not in (1, 2):
            raise StrainMapError(f"alpha_deg must have shape (3,) or (n, 3) as [AR, PE, SE] degrees, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise StrainMapError(f"alpha_deg must be finite degrees, got {a.tolist()}")
        lo = np.array([self.ar[0], self.pe[0], self.se[0]])
        hi = np.array([self.ar[-1], self.pe[-1], self.se[-1]])
        out: FloatArray = self._interpolator(np.clip(a, lo, hi).reshape(-1, 3))  # (n, n_tendons)
        return out[0] if a.ndim == 1 else out

    def combined_at(self, alpha_deg: ArrayLike, tendons: Sequence[str] | None = None) -> float:
        """Max over the tendons (or a subset) of the interpolated strain in percent at one pose (degrees)."""
        a = np.asarray(alpha_deg, dtype=np.float64)
        if a.shape != (3,):
            raise StrainMapError(f"combined_at takes one pose [AR, PE, SE] of shape (3,), got {a.shape}")
        return float(self.strain_at(a)[self.tendon_indices(tendons)].max())

    def combined_along(self, path_deg: ArrayLike, tendons: Sequence[str] | None = None) -> FloatArray:
        """(n,) max interpolated strain in percent along an (n, 3) path of poses in degrees."""
        s = self.strain_at(np.atleast_2d(np.asarray(path_deg, dtype=np.float64)))
        return s[:, self.tendon_indices(tendons)].max(axis=-1)

    def map_index(self, ar_deg: float) -> int:
        """Index of the map nearest to axial rotation ar_deg (degrees), clamped to the grid."""
        if not np.isfinite(ar_deg):
            raise StrainMapError(f"ar_deg must be finite degrees, got {ar_deg}")
        return int(np.clip(np.rint((ar_deg - self.ar[0]) / self.ar_step), 0, self.ar.size - 1))

    def slice_ar(self, i: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Map i: (pe (n_pe,), se (n_se,), strain (n_pe, n_se, n_tendons)), read-only views."""
        if not 0 <= i < self.ar.size:
            raise StrainMapError(f"map index {i} out of range; valid: 0..{self.ar.size - 1}")
        return self.pe, self.se, self.strain[i]

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write this set to path as a one-level strain-map file, atomically (see controller.maps.file)."""
        save_levels(path, [self])

    @classmethod
    def load(cls, path: str | os.PathLike[str], activation: float | None = None) -> Self:
        """Read and validate one set of a strain-map file (any version); StrainMapError if missing, foreign,
        newer or corrupt. A file with several activation levels needs `activation` (one of its levels)."""
        sets = cls.load_levels(path)
        if activation is None and len(sets) == 1:
            return sets[0]
        levels = [s.meta.activation for s in sets]
        if activation is None or activation not in levels:
            what = "has several activation levels" if activation is None else f"has no level {activation:g}"
            raise StrainMapError(f"{path} {what}; choose one of activation {levels}")
        return sets[levels.index(activation)]

    @classmethod
    def load_levels(cls, path: str | os.PathLike[str]) -> list[Self]:
        """Every level (one set per activation) of a strain-map file, in file order."""
        header, arrays = read_strainmap_file(path)
        if set(header) != {"tendons", "meta"} or not isinstance(header["tendons"], list):
            raise StrainMapError(f"{path} is corrupt: header keys {sorted(header)} or its tendons are malformed")
        out = []
        for k, meta_json in enumerate(header["meta"]):
            meta = StrainMapMeta.from_json(json.dumps(meta_json))
            strain, valid = arrays["strain"][k], arrays["valid"][k]
            out.append(cls(arrays["ar"], arrays["pe"], arrays["se"], header["tendons"], strain, meta, valid))
        return out

    @classmethod
    def from_baton(cls, folder: str | os.PathLike[str], **meta_overrides: Any) -> Self:
        """Import the BATON maps (SS_0.npy, IS_0.npy, SuS_0.npy, TM_0.npy, each (48, 45, 36) [AR][PE][SE],
        percent) from folder. meta_overrides replace fields of the default metadata (activation 0, source
        "baton")."""
        tendons, strain = read_baton(folder)
        meta = StrainMapMeta(**{"model": BATON_MODEL, "activation": 0.0, "source": "baton", **meta_overrides})
        return cls(*BATON_AXES, tendons, strain, meta)
