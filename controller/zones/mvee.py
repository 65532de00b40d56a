"""Minimum-volume enclosing ellipse (MVEE) of a 2-D point set.

Khachiyan's algorithm (the thesis's choice) on the vertices of the convex hull (SciPy's Qhull) only: the
MVEE of a set is the MVEE of its hull, and a hull has few vertices, so each iteration is cheap. It stops at a
small relative tolerance and then scales the ellipse so that it passes through the farthest hull vertex:
every input point satisfies (p - c)^T A (p - c) <= 1 (containment is exact, not up to the tolerance) and the
area is within a fraction of a percent of the optimum. Written by hand because neither NumPy nor SciPy ships an
MVEE; the algorithm is Khachiyan 1996 with the away steps of Todd and Yildirim (2007).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from controller.errors import ZoneError


class MVEE(NamedTuple):
    """center (2,), A (2, 2): the ellipse (p - c)^T A (p - c) <= 1; iterations used."""

    center: np.ndarray
    A: np.ndarray
    iterations: int


def hull_vertices(points: np.ndarray) -> np.ndarray:
    """The convex hull's vertices of (n, 2) points; ZoneError when they span no area."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 3:
        raise ZoneError(f"an enclosing ellipse needs at least 3 points in 2-D, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ZoneError("points for an enclosing ellipse must be finite")
    try:
        hull = ConvexHull(points)
    except QhullError as exc:
        raise ZoneError(f"points are collinear or coincident; they enclose no area ({len(points)} points)") from exc
    return points[hull.vertices]


def mvee(points: np.ndarray, tol: float = 1e-4, max_iter: int = 10_000) -> MVEE:
    """The (near-)minimum-volume ellipse enclosing all points (n, 2), containment guaranteed.

    tol: the relative optimality gap at which the iteration stops (max over the lifted Mahalanobis norms
    M_i / (d + 1) - 1 and the away gap); the area is then within about d * tol of the optimum before the
    final containment scaling.
    """
    P = hull_vertices(points)  # (m, 2)
    m, d = len(P), 2
    Q = np.vstack([P.T, np.ones(m)])  # (3, m) lifted points
    u = np.full(m, 1.0 / m)
    X_inv = np.linalg.inv((Q * u) @ Q.T)  # (3, 3)
    M = np.einsum("im,ij,jm->m", Q, X_inv, Q)  # (m,) lifted Mahalanobis norms; sum(u * M) == d + 1
    iterations = 0
    # Todd-Yildirim: Khachiyan's increase step on the farthest point, or an away step that takes weight off
    # the nearest supported point, whichever gap is larger; X^-1 and M follow by rank-one (Sherman-Morrison)
    # updates instead of a fresh inverse per iteration.
    for iterations in range(1, max_iter + 1):  # noqa: B007 (iterations is reported)
        j = int(np.argmax(M))
        support = u > 0.0
        k = int(np.flatnonzero(support)[np.argmin(M[support])])
        gap_up = M[j] / (d + 1.0) - 1.0
        gap_down = 1.0 - M[k] / (d + 1.0)
        if max(gap_up, gap_down) <= tol:
            break
        if gap_up >= gap_down:
            step = (M[j] - d - 1.0) / ((d + 1.0) * (M[j] - 1.0))
            v = X_inv @ Q[:, j]
            g = Q.T @ v
            denom = 1.0 - step + step * M[j]
            X_inv = (X_inv - (step / denom) * np.outer(v, v)) / (1.0 - step)
            M = (M - (step / denom) * g * g) / (1.0 - step)
            u *= 1.0 - step
            u[j] += step
        else:
            step = min((d + 1.0 - M[k]) / ((d + 1.0) * (M[k] - 1.0)), u[k] / (1.0 - u[k]))
            v = X_inv @ Q[:, k]
            g = Q.T @ v
            denom = 1.0 + step - step * M[k]
            X_inv = (X_inv + (step / denom) * np.outer(v, v)) / (1.0 + step)
            M = (M + (step / denom) * g * g) / (1.0 + step)
            u *= 1.0 + step
            u[k] -= step
            if u[k] < 1e-14:
                u[k] = 0.0
    u = u / u.sum()
    center = P.T @ u
    cov = (P.T * u) @ P - np.outer(center, center)
    A = np.linalg.inv(cov) / d
    diff = P - center
    scale = float(np.max(np.einsum("mi,ij,mj->m", diff, A, diff)))
    A = A / scale  # now the farthest hull vertex is on the boundary and none is outside
    return MVEE(center, 0.5 * (A + A.T), iterations)
