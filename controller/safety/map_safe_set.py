"""MapSafeSet: the safe set of one strain map, S = (range-of-motion box) minus (union of open ellipses).

It answers, in plain floats for the control tick: which ellipses contain [PE, SE], whether a point is in S,
and the nearest point of S to a point outside it. The nearest point is found on a precomputed sampling of
the boundary of S (the arcs of each ellipse that lie outside the other ellipses and inside the box, and the
parts of the box edges outside all ellipses; about `spacing_deg` apart) with SciPy's cKDTree, then refined on
its carrier curve (Newton on the ellipse, or projection on the edge) and kept only if still in S. Points
returned lie strictly outside every ellipse: boundary points are pushed out by a relative 1e-9.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from controller.zones import Ellipse, closest_point_local, local_closest_beta

_OUTWARD = 1.0 + 2e-9  # relative push of boundary points off the ellipse, so they test as outside
# A point is in S when every quadratic form is at least this: a margin of 1e-9 over the boundary, so that a
# point of S tests as outside however the form is evaluated (floats here, NumPy in Ellipse.contains).
_SAFE_VALUE = 1.0 + 1e-9
_CANDIDATES = 4  # nearest boundary samples refined per query (they may lie on different carriers)
_BISECTIONS = 40  # carrier-parameter bisections to a corner of S (at construction): to 1e-12 of a step


class FastEllipse:
    """An Ellipse unpacked into floats for per-tick use. Semi-axes a >= b (deg), rotation by angle."""

    __slots__ = ("a", "a11", "a12", "a22", "b", "c", "cx", "cy", "s")

    def __init__(self, e: Ellipse) -> None:
        self.cx, self.cy = float(e.center[0]), float(e.center[1])
        self.a11, self.a12, self.a22 = float(e.A[0, 0]), float(e.A[0, 1]), float(e.A[1, 1])
        self.a, self.b = e.semi_axes
        self.c, self.s = math.cos(e.angle), math.sin(e.angle)

    def value(self, pe: float, se: float) -> float:
        dx, dy = pe - self.cx, se - self.cy
        return self.a11 * dx * dx + 2.0 * self.a12 * dx * dy + self.a22 * dy * dy

    def to_local_xy(self, pe: float, se: float) -> tuple[float, float]:
        dx, dy = pe - self.cx, se - self.cy
        return self.c * dx + self.s * dy, -self.s * dx + self.c * dy

    def boundary_point(self, beta: float) -> tuple[float, float]:
        """The boundary point at parameter beta, pushed out by _OUTWARD. (PE, SE) degrees."""
        x, y = _OUTWARD * self.a * math.cos(beta), _OUTWARD * self.b * math.sin(beta)
        return self.cx + self.c * x - self.s * y, self.cy + self.s * x + self.c * y


class MapSafeSet:
    """The safe set of one map. ellipses: that map's zones; box: (pe_lo, pe_hi, se_lo, se_hi) degrees."""

    def __init__(self, ellipses: list[Ellipse], box: tuple[float, float, float, float], spacing_deg: float = 0.2):
        self.ellipses = [FastEllipse(e) for e in ellipses]
        self.box = box
        self.spacing = spacing_deg
        points, carrier, param, run_lo, run_hi = self._sample_boundary()
        self._points = points  # (m, 2) samples of the boundary of S
        self._carrier = carrier  # (m,) ellipse index, or -1..-4 for the box edges (bottom, top, left, right)
        self._param = param  # (m,) ellipse parameter beta (rad, unwrapped within its run) or edge coordinate (deg)
        self._run_lo, self._run_hi = run_lo, run_hi  # (m,) the ends of the visible run each sample lies on
        self._tree = cKDTree(points) if len(points) else None

    @property
    def empty(self) -> bool:
        """True when the ellipses leave no safe point in the box (to the sampling resolution)."""
        return bool(self.ellipses) and self._tree is None

    def containing(self, pe: float, se: float) -> list[int]:
        """Indices of the ellipses that contain (pe, se) strictly."""
        return [k for k, z in enumerate(self.ellipses) if z.value(pe, se) < 1.0]

    def in_box(self, pe: float, se: float) -> bool:
        lo_pe, hi_pe, lo_se, hi_se = self.box
        return lo_pe <= pe <= hi_pe and lo_se <= se <= hi_se

    def is_safe(self, pe: float, se: float, skip: int = -1) -> bool:
        """In the box and outside every ellipse (ellipse `skip` is not tested)."""
        if not self.in_box(pe, se):
            return False
        return all(z.value(pe, se) >= _SAFE_VALUE for k, z in enumerate(self.ellipses) if k != skip)

    def distance_lower_bound(self, pe: float, se: float, inside: list[int]) -> float:
        """A lower bound (deg) of the distance from (pe, se) to S: its distance to the boundary of each ellipse
        in `inside` (the ones containing it) and to the box, the largest of them."""
        lo_pe, hi_pe, lo_se, hi_se = self.box
        bound = math.hypot(pe - min(max(pe, lo_pe), hi_pe), se - min(max(se, lo_se), hi_se))
        for k in inside:
            z = self.ellipses[k]
            x, y = z.to_local_xy(pe, se)
            fx, fy = closest_point_local(z.a, z.b, x, y)
            bound = max(bound, math.hypot(fx - x, fy - y))
        return bound

    def clipped_if_safe(self, pe: float, se: float) -> tuple[float, float] | None:
        """For a point in no ellipse: the nearest point of the box, if it is in S (then it is the nearest
        point of S), else None."""
        lo_pe, hi_pe, lo_se, hi_se = self.box
        cpe, cse = min(max(pe, lo_pe), hi_pe), min(max(se, lo_se), hi_se)
        return (cpe, cse) if self.is_safe(cpe, cse) else None

    def nearest_safe_near(self, pe: float, se: float, q: tuple[float, float]) -> tuple[float, float]:
        """The local nearest point of S to (pe, se) continued from a previous one, q: the boundary samples
        nearest to q, each refined toward (pe, se) on its carrier. Used to keep a side (controller.safety.field)."""
        return self._best_refined(pe, se, q)

    def nearest_safe(self, pe: float, se: float) -> tuple[float, float]:
        """The nearest point of S to (pe, se): the nearest boundary samples, each refined on its carrier."""
        return self._best_refined(pe, se, (pe, se))

    def _best_refined(self, pe: float, se: float, around: tuple[float, float]) -> tuple[float, float]:
        """The point of S nearest to (pe, se) among the boundary samples nearest to `around` and their
        refinements toward (pe, se)."""
        if self._tree is None:
            raise RuntimeError("this map has no safe point (SafetyField refuses such zone sets)")
        _, idx = self._tree.query(around, k=min(_CANDIDATES, len(self._points)))
        best, best_d = (pe, se), math.inf
        refined: set[int] = set()
        for j in np.atleast_1d(idx):
            sample = (float(self._points[j, 0]), float(self._points[j, 1]))
            dist = math.hypot(sample[0] - pe, sample[1] - se)
            if dist < best_d:
                best, best_d = sample, dist
            if self._carrier[j] in refined:
                continue  # one refinement per carrier: it finds that carrier's nearest point of S
            refined.add(int(self._carrier[j]))
            cand = self._refine(int(j), pe, se)
            d = math.hypot(cand[0] - pe, cand[1] - se)
            if d < best_d:
                best, best_d = cand, d
        return best

    def _refine(self, j: int, pe: float, se: float) -> tuple[float, float]:
        """From sample j (in S), the carrier's nearest point to (pe, se) within the visible run of sample j:
        the carrier's local nearest point (Newton on the ellipse, projection on an edge) clamped to the run's
        ends, which are the corners of S where the nearest point lies when the free one is hidden."""
        carrier, t0 = int(self._carrier[j]), float(self._param[j])
        if carrier >= 0:
            z = self.ellipses[carrier]
            x, y = z.to_local_xy(pe, se)
            t1 = local_closest_beta(z.a, z.b, x, y, t0)  # within pi/2 of t0: same unwrapping as the run
            if t1 is None:
                return float(self._points[j, 0]), float(self._points[j, 1])
        else:
            t1 = pe if carrier in (-1, -2) else se
        t = min(max(t1, float(self._run_lo[j])), float(self._run_hi[j]))
        point = self._carrier_point(carrier)(t)
        if not self.is_safe(*point):  # only if a zone hides part of a run between two samples
            return float(self._points[j, 0]), float(self._points[j, 1])
        return point

    def _carrier_point(self, carrier: int) -> Callable[[float], tuple[float, float]]:
        if carrier >= 0:
            return self.ellipses[carrier].boundary_point
        lo_pe, hi_pe, lo_se, hi_se = self.box
        fixed = (lo_se, hi_se, lo_pe, hi_pe)[-1 - carrier]
        if carrier in (-1, -2):
            return lambda t: (t, fixed)
        return lambda t: (fixed, t)

    def _carriers(self) -> list[tuple[int, np.ndarray, bool]]:
        """(carrier, parameters in order, closed curve?) for every ellipse and box edge."""
        lo_pe, hi_pe, lo_se, hi_se = self.box
        out = []
        for k, z in enumerate(self.ellipses):
            perimeter = math.pi * (3 * (z.a + z.b) - math.sqrt((3 * z.a + z.b) * (z.a + 3 * z.b)))  # Ramanujan
            n = max(64, math.ceil(perimeter / self.spacing))
            out.append((k, np.linspace(0.0, 2 * math.pi, n, endpoint=False), True))
        for edge, (lo, hi) in enumerate(((lo_pe, hi_pe), (lo_pe, hi_pe), (lo_se, hi_se), (lo_se, hi_se))):
            out.append((-1 - edge, np.linspace(lo, hi, max(2, math.ceil((hi - lo) / self.spacing) + 1)), False))
        return out

    def _sample_boundary(self) -> tuple[np.ndarray, ...]:
        """Samples of the boundary of S with their carrier, unwrapped parameter and visible run [lo, hi]."""
        cols: list[list[np.ndarray]] = [[], [], [], [], []]
        for carrier, T, closed in self._carriers():
            point_at = self._carrier_point(carrier)
            P = np.array([point_at(float(t)) for t in T]) if carrier < 0 else self._ellipse_points(carrier, T)
            valid = self._safe_mask(P)
            if not valid.any():
                continue
            n = len(T)
            period = 2 * math.pi if closed else 0.0
            if closed and valid.all():
                lo = np.full(n, -math.inf)
                hi = np.full(n, math.inf)
                cols_t = T
            else:
                lo, hi = np.empty(n), np.empty(n)
                # scan from just after an invalid sample, so that no run wraps past the scan's end; samples
                # visited after the wrap get +2 pi, so every run's parameters increase
                start = int(np.flatnonzero(~valid)[0]) + 1 if closed else 0
                order = [(start + i) % n for i in range(n)]
                cols_t = T + period * (np.arange(n) < start)
                step = T[1] - T[0]
                run: list[int] = []
                for i in [*order, -1]:
                    if i >= 0 and valid[i]:
                        run.append(i)
                        continue
                    if run:
                        t_first, t_last = cols_t[run[0]], cols_t[run[-1]]
                        open_lo = not closed and run[0] == 0  # a box corner: the edge's own end
                        open_hi = not closed and run[-1] == n - 1
                        lo[run] = t_first if open_lo else self._edge_of_s(point_at, t_first, t_first - step)
                        hi[run] = t_last if open_hi else self._edge_of_s(point_at, t_last, t_last + step)
                        run = []
            keep = valid
            cols[0].append(P[keep])
            cols[1].append(np.full(int(keep.sum()), carrier))
            cols[2].append(cols_t[keep])
            cols[3].append(lo[keep])
            cols[4].append(hi[keep])
        if not cols[0]:
            return np.empty((0, 2)), np.empty(0, int), np.empty(0), np.empty(0), np.empty(0)
        return tuple(np.concatenate(c) for c in cols)

    def _edge_of_s(self, point_at: Callable[[float], tuple[float, float]], good: float, bad: float) -> float:
        """Bisect the carrier parameter between a point in S (good) and one not in S (bad)."""
        for _ in range(_BISECTIONS):
            mid = 0.5 * (good + bad)
            if self.is_safe(*point_at(mid)):
                good = mid
            else:
                bad = mid
        return good

    def _ellipse_points(self, k: int, beta: np.ndarray) -> np.ndarray:
        z = self.ellipses[k]
        x, y = _OUTWARD * z.a * np.cos(beta), _OUTWARD * z.b * np.sin(beta)
        return np.stack([z.cx + z.c * x - z.s * y, z.cy + z.s * x + z.c * y], axis=-1)

    def _safe_mask(self, P: np.ndarray) -> np.ndarray:
        lo_pe, hi_pe, lo_se, hi_se = self.box
        keep = (P[:, 0] >= lo_pe) & (P[:, 0] <= hi_pe) & (P[:, 1] >= lo_se) & (P[:, 1] <= hi_se)
        for z in self.ellipses:
            dx, dy = P[:, 0] - z.cx, P[:, 1] - z.cy
            keep &= z.a11 * dx * dx + 2.0 * z.a12 * dx * dy + z.a22 * dy * dy >= _SAFE_VALUE
        return keep
