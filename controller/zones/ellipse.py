"""Ellipse: one unsafe zone on one strain map, in map coordinates p = [PE, SE] in degrees.

Inside is (p - c)^T A (p - c) < 1 (thesis, eq. A.1); the boundary itself counts as safe.

Two closest-boundary-point methods, tested against each other:
- `closest_boundary_point_brent`: the thesis's formulation (Appendix A.2, with the typo fixed as in
  MISSION.md): rotate and translate p into the ellipse's frame, reflect it into the first quadrant, and find
  the zero of f(beta) = (a^2 - b^2) sin(beta) cos(beta) - a p_x sin(beta) + b p_y cos(beta) on [0, pi/2] with
  SciPy's Brent solver (brentq).
- `closest_boundary_point`: the same root found by a bracketed Newton iteration in plain floats (the
  per-tick form, `closest_point_local`, is what controller.safety calls), with the degenerate cases (the
  centre, the axes, a circle, a very eccentric ellipse) handled explicitly.

f(beta) is minus the derivative of half the squared distance |x(beta) - p|^2 / 2 along the boundary
x(beta) = [a cos(beta), b sin(beta)]; for p strictly inside the first quadrant it has exactly one zero in
(0, pi/2), the closest point. On the major axis between the foci' evolute cusps (|x| < (a^2 - b^2) / a) the
closest point is not unique (the medial axis): there both methods return the +minor-axis side.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from controller.errors import ZoneError

_NEWTON_TOL_RAD = 1e-13
_NEWTON_MAX_ITER = 60


@dataclass(frozen=True, eq=False)
class Ellipse:
    """An ellipse in map coordinates [PE, SE] (degrees).

    center: (2,) [PE, SE] in degrees. A: (2, 2) symmetric positive definite, in 1/deg^2.
    Derived (read-only): semi_axes (a >= b, degrees), angle (rad, of the major axis from the +PE axis,
    in (-pi/2, pi/2]), R (2, 2) rotation from the ellipse frame to map coordinates.
    """

    center: np.ndarray
    A: np.ndarray
    semi_axes: tuple[float, float] = field(init=False)
    angle: float = field(init=False)
    R: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        center = np.array(self.center, dtype=float).reshape(-1)
        A = np.array(self.A, dtype=float)
        if center.shape != (2,) or not np.all(np.isfinite(center)):
            raise ZoneError(f"ellipse center must be 2 finite numbers [PE, SE] in degrees, got {self.center!r}")
        if A.shape != (2, 2) or not np.all(np.isfinite(A)):
            raise ZoneError(f"ellipse A must be a finite 2x2 matrix, got {self.A!r}")
        if abs(A[0, 1] - A[1, 0]) > 1e-9 * max(1.0, float(np.abs(A).max())):
            raise ZoneError(f"ellipse A must be symmetric, got {A.tolist()}")
        A = 0.5 * (A + A.T)
        eigval, eigvec = np.linalg.eigh(A)  # ascending: the smallest eigenvalue is the major axis
        if eigval[0] <= 0.0:
            raise ZoneError(f"ellipse A must be positive definite; its eigenvalues are {eigval.tolist()}")
        a, b = 1.0 / math.sqrt(eigval[0]), 1.0 / math.sqrt(eigval[1])
        major = eigvec[:, 0]
        if major[0] < 0 or (major[0] == 0 and major[1] < 0):
            major = -major
        angle = math.atan2(major[1], major[0])
        c, s = math.cos(angle), math.sin(angle)
        R = np.array([[c, -s], [s, c]])
        for name, value in (("center", center), ("A", A), ("R", R)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "semi_axes", (a, b))
        object.__setattr__(self, "angle", angle)

    @classmethod
    def from_axes(cls, center: np.ndarray | list[float], a: float, b: float, angle: float) -> Ellipse:
        """The ellipse with semi-axes a and b (degrees) whose a-axis is at `angle` (rad) from +PE."""
        if not (a > 0 and b > 0 and math.isfinite(a) and math.isfinite(b) and math.isfinite(angle)):
            raise ZoneError(f"semi-axes must be finite and positive, angle finite; got {a}, {b}, {angle}")
        c, s = math.cos(angle), math.sin(angle)
        R = np.array([[c, -s], [s, c]])
        return cls(np.asarray(center, dtype=float), R @ np.diag([1.0 / a**2, 1.0 / b**2]) @ R.T)

    def value(self, p: np.ndarray | list[float]) -> float:
        """The quadratic form (p - c)^T A (p - c): < 1 inside, 1 on the boundary."""
        d = np.asarray(p, dtype=float) - self.center
        return float(d @ self.A @ d)

    def contains(self, p: np.ndarray | list[float]) -> bool:
        """True when p = [PE, SE] (degrees) is strictly inside (thesis eq. A.1)."""
        return self.value(p) < 1.0

    def to_local(self, p: np.ndarray | list[float]) -> np.ndarray:
        """p in the ellipse frame: origin at the centre, x along the major axis. (2,) degrees."""
        return self.R.T @ (np.asarray(p, dtype=float) - self.center)

    def from_local(self, q: np.ndarray) -> np.ndarray:
        """The inverse of to_local."""
        return self.center + self.R @ q

    def boundary(self, beta: np.ndarray | float) -> np.ndarray:
        """Boundary points at parameters beta (rad): (..., 2) in map coordinates."""
        beta = np.asarray(beta, dtype=float)
        a, b = self.semi_axes
        local = np.stack([a * np.cos(beta), b * np.sin(beta)], axis=-1)
        return self.center + local @ self.R.T

    def closest_boundary_point(self, p: np.ndarray | list[float]) -> np.ndarray:
        """The point of the boundary closest to p (inside or outside), (2,) [PE, SE] in degrees."""
        q = self.to_local(p)
        a, b = self.semi_axes
        x, y = closest_point_local(a, b, float(q[0]), float(q[1]))
        return self.from_local(np.array([x, y]))

    def closest_boundary_point_brent(self, p: np.ndarray | list[float]) -> np.ndarray:
        """As closest_boundary_point, by the thesis's Brent formulation (Appendix A.2)."""
        q = self.to_local(p)
        a, b = self.semi_axes
        px, py = abs(float(q[0])), abs(float(q[1]))
        c2 = a * a - b * b
        if py == 0.0:  # on the major axis f(0) = 0 even where beta = 0 is the farthest point
            x0, y0 = _on_major_axis(a, b, px)
        elif px == 0.0:
            x0, y0 = 0.0, b
        else:

            def f(beta: float) -> float:
                return c2 * math.sin(beta) * math.cos(beta) - a * px * math.sin(beta) + b * py * math.cos(beta)

            beta = brentq(f, 0.0, math.pi / 2, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
            x0, y0 = a * math.cos(beta), b * math.sin(beta)
        return self.from_local(np.array([math.copysign(x0, q[0]), math.copysign(y0, q[1])]))

    def to_dict(self) -> dict[str, list[float] | list[list[float]]]:
        """JSON-ready: {"center": [PE, SE], "A": [[a11, a12], [a21, a22]]}."""
        return {"center": self.center.tolist(), "A": self.A.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Ellipse:
        """The inverse of to_dict, validated."""
        try:
            return cls(np.asarray(data["center"], dtype=float), np.asarray(data["A"], dtype=float))
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, ZoneError):
                raise
            raise ZoneError(f"an ellipse needs 'center' (2 numbers) and 'A' (2x2 numbers): {exc}") from exc

    def __repr__(self) -> str:
        a, b = self.semi_axes
        return (
            f"Ellipse(center=[{self.center[0]:.2f}, {self.center[1]:.2f}] deg, "
            f"semi_axes=({a:.2f}, {b:.2f}) deg, angle={math.degrees(self.angle):.1f} deg)"
        )


def _on_major_axis(a: float, b: float, px: float) -> tuple[float, float]:
    """Closest boundary point (first quadrant) for p = (px >= 0, 0) in the ellipse frame."""
    c2 = a * a - b * b
    if px * a < c2:  # inside the evolute's cusp: two symmetric closest points; take +y
        x0 = a * a * px / c2
        return x0, b * math.sqrt(max(0.0, 1.0 - (x0 / a) ** 2))
    return a, 0.0


def closest_point_local(a: float, b: float, x: float, y: float) -> tuple[float, float]:
    """Closest boundary point of the axis-aligned ellipse (a >= b > 0) to (x, y), all in the ellipse frame.

    Plain-float bracketed Newton on the thesis's f(beta) in the first quadrant, then reflected back. Written by
    hand because a SciPy solver call costs more than the whole iteration (this runs every control tick).
    """
    px, py = abs(x), abs(y)
    if py == 0.0:
        x0, y0 = _on_major_axis(a, b, px)
    elif px == 0.0:
        x0, y0 = 0.0, b
    else:
        c2 = a * a - b * b
        ap, bp = a * px, b * py
        lo, hi = 0.0, math.pi / 2  # f(lo) > 0 > f(hi)
        beta = math.atan2(py * a, px * b)  # the angle of p in the scaled (circle) frame: a close guess
        for _ in range(_NEWTON_MAX_ITER):
            s, c = math.sin(beta), math.cos(beta)
            f = c2 * s * c - ap * s + bp * c
            if f > 0.0:
                lo = beta
            else:
                hi = beta
            df = c2 * (c * c - s * s) - ap * c - bp * s
            if df < 0.0:
                step = f / df
                if abs(step) < _NEWTON_TOL_RAD:
                    beta -= step  # converged (before the bracket test: at the root, beta is an end of it)
                    break
                new = beta - step
            else:
                new = -1.0  # Newton would head away from the root: bisect
            if not (lo < new < hi):
                new = 0.5 * (lo + hi)  # Newton left the bracket: bisect
            if hi - lo < _NEWTON_TOL_RAD:
                beta = new
                break
            beta = new
        x0, y0 = a * math.cos(beta), b * math.sin(beta)
    return math.copysign(x0, x), math.copysign(y0, y)


def local_closest_beta(a: float, b: float, x: float, y: float, beta0: float) -> float | None:
    """The local minimum of the distance from (x, y) to the boundary nearest to parameter beta0 (rad).

    Newton on f(beta) = (a^2 - b^2) sin cos - a x sin + b y cos (valid in every quadrant), started at beta0.
    Returns the parameter of a strict local minimum reached without leaving beta0 +- pi/2, or None when there
    is none nearby (the local minimum that beta0 followed has vanished). Used to keep the side a patient
    entered a zone from (see controller.safety).
    """
    c2 = a * a - b * b
    beta = beta0
    for _ in range(_NEWTON_MAX_ITER):
        s, c = math.sin(beta), math.cos(beta)
        f = c2 * s * c - a * x * s + b * y * c
        df = c2 * (c * c - s * s) - a * x * c - b * y * s  # = -(second derivative of half squared distance)
        if df >= 0.0:
            if abs(f) <= 1e-12 * a * a and df <= 1e-12 * a * a:
                return beta  # flat: the centre of a circle, where every boundary point is nearest
            return None  # not in the basin of a local minimum
        step = f / df
        step = max(-0.25, min(0.25, step))  # damped: never jump to another basin
        beta -= step
        if abs(beta - beta0) > math.pi / 2:
            return None
        if abs(step) < _NEWTON_TOL_RAD:
            s, c = math.sin(beta), math.cos(beta)
            if c2 * (c * c - s * s) - a * x * c - b * y * s < 0.0:
                return beta
            return None
    return None
