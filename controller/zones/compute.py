"""Unsafe zones: which grid points of each strain map are above a threshold, grouped and enclosed by ellipses.

For each map (one AR value): the unsafe grid points (strain above the threshold: the max over tendons
against one number, or any tendon against its own number), clustered with scikit-learn's DBSCAN (min_samples
1, eps just above the grid diagonal so that diagonal neighbours join, as in the thesis), and one
minimum-volume enclosing ellipse per cluster. The ellipse encloses the corners of the clusters' grid cells
(a cell is the step-sized square centred on its grid point), so every unsafe grid point lies strictly
inside a zone, and a single point or a straight line of points gives a real ellipse.

Methods:
- "mvee": one ellipse per cluster (the thesis).
- "tight": a cluster whose ellipse encloses more safe grid points than `max_excess` times its own unsafe
  points is split in two across the ellipse's major axis (at the median), recursively, and each part gets its
  own ellipse. Coverage stays complete (every part's cells are enclosed); the zones overlap, and
  controller.safety.SafetyField keeps the reference outside all of them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sklearn.cluster import DBSCAN

from controller.errors import ZoneError
from controller.maps import StrainMapSet
from controller.zones.ellipse import Ellipse
from controller.zones.mvee import mvee
from controller.zones.zone_set import ZONE_METHODS, Threshold, ZoneSet, check_threshold

__all__ = ["ZoneMetrics", "compute_zones", "unsafe_mask", "zone_metrics"]

_MAX_SPLIT_DEPTH = 6


def unsafe_mask(maps: StrainMapSet, threshold: Threshold) -> np.ndarray:
    """Bool [ar, pe, se]: strain above the threshold (percent), or a pose that could not be computed
    (maps.valid False: unknown strain counts as unsafe, conservatively). See check_threshold for the forms."""
    checked = check_threshold(threshold, maps.tendons)
    mask = ~maps.valid
    if isinstance(checked, dict):
        for name, value in checked.items():
            mask = mask | (maps.strain[..., maps.tendons.index(name)] > value)
        return mask
    return mask | (maps.combined() > checked)


def _cell_corners(points: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(4n, 2) corners of the cells (half-widths `half`, degrees) centred on (n, 2) points."""
    offsets = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], dtype=float) * half
    return (points[:, None, :] + offsets[None, :, :]).reshape(-1, 2)


def _enclose(points: np.ndarray, half: np.ndarray) -> Ellipse:
    fit = mvee(_cell_corners(points, half))
    return Ellipse(fit.center, fit.A)


def _inside(ellipse: Ellipse, grid_points: np.ndarray) -> np.ndarray:
    d = grid_points - ellipse.center
    return np.einsum("ni,ij,nj->n", d, ellipse.A, d) < 1.0


def _split_enclose(
    points: np.ndarray, half: np.ndarray, safe_points: np.ndarray, max_excess: float, depth: int
) -> list[Ellipse]:
    """Ellipses covering `points`, split while an ellipse holds too many safe points ("tight")."""
    ellipse = _enclose(points, half)
    if depth >= _MAX_SPLIT_DEPTH or len(points) < 2 or len(safe_points) == 0:
        return [ellipse]
    excess = int(np.count_nonzero(_inside(ellipse, safe_points)))
    if excess <= max_excess * len(points):
        return [ellipse]
    axis = ellipse.R[:, 0]
    proj = (points - ellipse.center) @ axis
    cut = float(np.median(proj))
    parts = [points[proj <= cut], points[proj > cut]]
    if min(len(p) for p in parts) == 0:
        return [ellipse]
    out: list[Ellipse] = []
    for part in parts:  # a part need not be connected; a loose ellipse of it is split again
        out.extend(_split_enclose(part, half, safe_points, max_excess, depth + 1))
    return out


def _clusters(points: np.ndarray, eps: float) -> list[np.ndarray]:
    if len(points) == 1:
        return [points]
    labels = DBSCAN(eps=eps, min_samples=1).fit_predict(points)
    return [points[labels == k] for k in range(labels.max() + 1)]


def compute_zones(maps: StrainMapSet, threshold: Threshold, method: str = "mvee", max_excess: float = 0.5) -> ZoneSet:
    """The unsafe zones of every map for `threshold` (percent strain). See the module docstring.

    max_excess: for method "tight", the largest ratio of enclosed safe grid points to a part's own unsafe
    points before that part is split.
    """
    if method not in ZONE_METHODS:
        raise ZoneError(f"unknown zone method {method!r}; available: {list(ZONE_METHODS)}")
    if not (math.isfinite(max_excess) and max_excess >= 0):
        raise ZoneError(f"max_excess must be a finite number >= 0, got {max_excess}")
    checked = check_threshold(threshold, maps.tendons)
    mask = unsafe_mask(maps, checked)
    half = 0.5 * np.array([maps.pe_step, maps.se_step])
    eps = 1.01 * math.hypot(maps.pe_step, maps.se_step)  # joins diagonal neighbours, not two steps apart
    PE, SE = np.meshgrid(maps.pe, maps.se, indexing="ij")
    grid = np.stack([PE, SE], axis=-1)  # (n_pe, n_se, 2)
    per_map: list[tuple[Ellipse, ...]] = []
    for i in range(len(maps.ar)):
        unsafe = grid[mask[i]]  # (k, 2)
        if len(unsafe) == 0:
            per_map.append(())
            continue
        ellipses: list[Ellipse] = []
        safe = grid[~mask[i]]
        for cluster in _clusters(unsafe, eps):
            if method == "mvee":
                ellipses.append(_enclose(cluster, half))
            else:
                ellipses.extend(_split_enclose(cluster, half, safe, max_excess, 0))
        per_map.append(tuple(ellipses))
    threshold_out: float | dict[str, float] = checked
    return ZoneSet(
        ar=maps.ar,
        pe=maps.pe,
        se=maps.se,
        threshold=threshold_out,
        method=method,
        zones=tuple(per_map),
        tendons=tuple(maps.tendons),
    )


class ZoneMetrics(NamedTuple):
    """How well zones fit the unsafe grid points (counts over all maps)."""

    unsafe_points: int  # grid points above the threshold
    unsafe_covered: int  # of those, inside some zone of their map (must equal unsafe_points)
    safe_points: int  # grid points at or below the threshold
    safe_inside: int  # of those, inside some zone: the zones' conservativeness
    ellipses: int

    @property
    def coverage(self) -> float:
        return self.unsafe_covered / self.unsafe_points if self.unsafe_points else 1.0

    @property
    def safe_inside_fraction(self) -> float:
        """Fraction of safe grid points wrongly inside a zone (0 is ideal)."""
        return self.safe_inside / self.safe_points if self.safe_points else 0.0


def zone_metrics(maps: StrainMapSet, zones: ZoneSet, threshold: Threshold | None = None) -> ZoneMetrics:
    """Coverage and conservativeness of `zones` on the grid of `maps` (threshold defaults to the zones')."""
    if len(zones) != len(maps.ar) or not np.array_equal(zones.ar, maps.ar):
        raise ZoneError("the zones were computed for another AR grid than these maps")
    mask = unsafe_mask(maps, zones.threshold if threshold is None else threshold)
    PE, SE = np.meshgrid(maps.pe, maps.se, indexing="ij")
    grid = np.stack([PE.ravel(), SE.ravel()], axis=-1)
    covered = safe_inside = 0
    for i, ellipses in enumerate(zones):
        inside = np.zeros(len(grid), dtype=bool)
        for e in ellipses:
            inside |= _inside(e, grid)
        m = mask[i].ravel()
        covered += int(np.count_nonzero(inside & m))
        safe_inside += int(np.count_nonzero(inside & ~m))
    n_unsafe = int(np.count_nonzero(mask))
    return ZoneMetrics(n_unsafe, covered, mask.size - n_unsafe, safe_inside, zones.count)
