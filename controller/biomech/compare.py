"""Compare two strain-map sets: per-tendon differences, and the overlap of their unsafe zones.

On the poses both grids share (axis values equal within 1e-9 degrees) and both sets computed (valid):
per tendon the median, 95th percentile and maximum of |a - b| in percent strain; at a threshold
(percent, on the max over the shared tendons) the intersection over union of the unsafe grid points
(`unsafe_iou`) and of the grid points inside the zones' ellipses (`zone_iou`, controller.zones, "mvee"),
and the share of b's unsafe grid points that a's zones enclose (`coverage`: with b the reference, how much
of what it calls unsafe a's zones would keep the patient out of; 1.0 when b has none).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from controller.errors import StrainMapError
from controller.maps import StrainMapMeta, StrainMapSet
from controller.zones import compute_zones, unsafe_mask


class TendonDifference(NamedTuple):
    median: float  # percent strain
    p95: float
    max: float


class MapComparison(NamedTuple):
    """Differences on the shared grid (see the module docstring)."""

    poses: int  # shared poses valid in both
    per_tendon: dict[str, TendonDifference]
    threshold: float  # percent
    unsafe_iou: float
    zone_iou: float
    coverage: float  # share of b's unsafe grid points inside a's zone ellipses
    worst: list[tuple[str, tuple[float, float, float], float]]  # (tendon, [AR, PE, SE] deg, a - b) largest |diff|


def _shared(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    ia, ib = np.nonzero(np.abs(a[:, None] - b[None, :]) < 1e-9)
    return ia, ib


def _restrict(maps: StrainMapSet, idx: list[NDArray[np.intp]], tendons: list[str]) -> StrainMapSet:
    ar, pe, se = (ax[i] for ax, i in zip((maps.ar, maps.pe, maps.se), idx, strict=True))
    sub = np.ix_(*idx)
    strain = maps.strain[sub][..., maps.tendon_indices(tendons)]
    meta = StrainMapMeta(model=maps.meta.model, activation=maps.meta.activation, source=maps.meta.source)
    return StrainMapSet(ar, pe, se, tendons, strain, meta, maps.valid[sub])


def _inside_zones(maps: StrainMapSet, threshold: float) -> NDArray[np.bool_]:
    zones = compute_zones(maps, threshold)
    PE, SE = np.meshgrid(maps.pe, maps.se, indexing="ij")
    grid = np.stack([PE, SE], axis=-1)  # (n_pe, n_se, 2)
    out = np.zeros(maps.strain.shape[:3], dtype=bool)
    for i, ellipses in enumerate(zones):
        for e in ellipses:
            d = grid - e.center
            out[i] |= np.einsum("...i,ij,...j->...", d, e.A, d) < 1.0
    return out


def _iou(x: NDArray[np.bool_], y: NDArray[np.bool_]) -> float:
    union = np.count_nonzero(x | y)
    return float(np.count_nonzero(x & y) / union) if union else 1.0


def _covered(inside: NDArray[np.bool_], unsafe: NDArray[np.bool_]) -> float:
    n = np.count_nonzero(unsafe)
    return float(np.count_nonzero(inside & unsafe) / n) if n else 1.0


def compare_sets(a: StrainMapSet, b: StrainMapSet, threshold: float = 2.4, n_worst: int = 5) -> MapComparison:
    """Compare a with b (see the module docstring); StrainMapError if they share no grid or tendon."""
    tendons = [t for t in a.tendons if t in b.tendons]
    pairs = [_shared(x, y) for x, y in ((a.ar, b.ar), (a.pe, b.pe), (a.se, b.se))]
    if not tendons or any(len(ia) < 2 for ia, _ in pairs):
        raise StrainMapError("the two sets share no tendon or fewer than 2 values on some axis; nothing to compare")
    sa = _restrict(a, [p[0] for p in pairs], tendons)
    sb = _restrict(b, [p[1] for p in pairs], tendons)
    both = sa.valid & sb.valid
    diff = sa.strain - sb.strain  # (n_ar, n_pe, n_se, n_t)
    per_tendon = {}
    for k, t in enumerate(tendons):
        d = np.abs(diff[..., k][both])
        per_tendon[t] = TendonDifference(float(np.median(d)), float(np.percentile(d, 95)), float(d.max()))
    masked = np.where(both[..., None], np.abs(diff), -1.0)
    order = np.argsort(masked, axis=None)[::-1][:n_worst]
    worst = []
    for flat in order:
        i, j, k, t = np.unravel_index(flat, masked.shape)
        pose = (float(sa.ar[i]), float(sa.pe[j]), float(sa.se[k]))
        worst.append((tendons[t], pose, float(diff[i, j, k, t])))
    unsafe_b, inside_a = unsafe_mask(sb, threshold), _inside_zones(sa, threshold)
    return MapComparison(
        poses=int(np.count_nonzero(both)),
        per_tendon=per_tendon,
        threshold=threshold,
        unsafe_iou=_iou(unsafe_mask(sa, threshold), unsafe_b),
        zone_iou=_iou(inside_a, _inside_zones(sb, threshold)),
        coverage=_covered(inside_a, unsafe_b),
        worst=worst,
    )
