"""Shoulder registration: the shoulder centre and the upper-arm length from elbow positions on a sphere.

While the therapist moves the patient's arm (the robot transparent, controller.control.modes), the arm frame's
origin (the elbow, controller.robot.brace) stays at the upper-arm length from the glenohumeral centre: the
elbow positions lie on a sphere about the shoulder. `fit_sphere(points_m)` finds it:

1. the positions are thinned to one every `min_spacing_m` (2 mm) along the path, so that the poses where the arm
   rests do not outweigh the ones it passed through;
2. an algebraic fit (|p|^2 = 2 c.p + r^2 - |c|^2, linear least squares) gives the start;
3. a geometric fit (scipy.optimize.least_squares on |p_i - c| - r, soft-L1 loss with a 5 mm scale, so that a
   slip of the brace or a jerk does not pull the centre) refines it;
4. the spread of the poses is checked: the elbow directions seen from the centre must cover enough of the
   sphere in two directions (`spread_deg`, the principal angular standard deviations), and the centre must be
   determined by them (`amplification`: how much a point error moves the centre, from the fit's Jacobian).

Too little motion (too few points, motion in one plane only, a small patch of the sphere) is refused with a
RegistrationError that says what was measured and what is needed. A fit that passes carries a verdict: "good",
or "poor" with its reasons (the residual or the centre's uncertainty too large: the shoulder itself moved,
the brace slipped, or the poses were too close together).

Frames and units: points and centre in one frame (the robot base frame in use), m; angles in degrees. Pure
numpy/scipy.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple, get_args

import numpy as np
from scipy.optimize import least_squares

from controller.body_size import UPPER_ARM_LENGTH_M
from controller.errors import ControllerError

Verdict = Literal["good", "poor"]
VERDICTS: tuple[Verdict, ...] = get_args(Verdict)

MIN_SPACING_M = 0.002  # m between kept points along the path
MIN_POINTS = 30  # kept points (after the spacing): at 2 mm, 6 cm of elbow path
MIN_SPREAD_DEG = 5.0  # deg: the smaller principal angular standard deviation of the elbow directions
MAX_AMPLIFICATION = 100.0  # centre error per point error beyond which the centre is undetermined
GOOD_RMS_M = 0.005  # m: residual RMS of a good fit
GOOD_UNCERTAINTY_M = 0.010  # m: amplification * RMS of a good fit
ROBUST_SCALE_M = 0.005  # m: the soft-L1 loss's scale (residuals beyond it count linearly)


class RegistrationError(ControllerError, ValueError):
    """The positions cannot give a shoulder centre: too few, not finite, or too little motion. `measured`
    holds the figures that were measured (names with units) for the message's reader."""

    def __init__(self, message: str, measured: dict[str, float] | None = None) -> None:
        super().__init__(message)
        self.measured = dict(measured or {})


class SphereFit(NamedTuple):
    """A registration's result.

    centre_m (3,): the shoulder centre, in the frame of the points (m, read-only); radius_m: the upper-arm
    length (shoulder centre to elbow), m; rms_m, max_residual_m: |p - c| - r over the kept points, m;
    n_points: kept points (n_samples: given); spread_deg (major, minor): principal angular standard deviations
    of the elbow directions about their mean, deg; coverage_deg: the largest angle between the mean direction
    and a point's, deg; amplification: the largest centre error per unit of a systematic point error
    (dimensionless, >= 1; sqrt of the largest eigenvalue of the centre block of (J^T J / n)^-1); uncertainty_m:
    amplification * rms_m, an estimate (not a bound) of the centre's error if the residuals follow the pose
    (a radial error delta(u) moves the centre by at most amplification * rms(delta) to first order; the part of
    delta that looks like a shifted sphere leaves no residual); independent noise gives about 1/sqrt(n) of it;
    verdict and reasons (empty when good).
    """

    centre_m: np.ndarray
    radius_m: float
    rms_m: float
    max_residual_m: float
    n_points: int
    n_samples: int
    spread_deg: tuple[float, float]
    coverage_deg: float
    amplification: float
    uncertainty_m: float
    verdict: Verdict
    reasons: tuple[str, ...]

    def as_dict(self) -> dict[str, object]:
        """JSON-ready (lists and floats), for the session summary and the API."""
        d = self._asdict()
        d["centre_m"] = [float(v) for v in self.centre_m]
        d["spread_deg"] = [float(v) for v in self.spread_deg]
        d["reasons"] = list(self.reasons)
        return d


def thin_path(points_m: np.ndarray, min_spacing_m: float = MIN_SPACING_M) -> np.ndarray:
    """(k, 3): the points, in order, keeping one whenever it is at least min_spacing_m from the last kept one."""
    kept = [0] if len(points_m) else []
    last = points_m[0] if len(points_m) else None
    for i in range(1, len(points_m)):
        if float(np.linalg.norm(points_m[i] - last)) >= min_spacing_m:
            kept.append(i)
            last = points_m[i]
    return points_m[kept]


def algebraic_sphere(points_m: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) of the algebraic least-squares sphere (Kasa): |p|^2 = 2 c.p + d, r^2 = d + |c|^2.
    Centred on the points' mean for conditioning. RegistrationError if the system is degenerate."""
    mean = points_m.mean(axis=0)
    x = points_m - mean  # (n, 3)
    A = np.hstack((2.0 * x, np.ones((len(x), 1))))  # (n, 4)
    b = np.einsum("ij,ij->i", x, x)  # (n,)
    sol, _, rank, _ = np.linalg.lstsq(A, b, rcond=None)
    if rank < 4:
        raise RegistrationError(
            "too little motion: the positions lie in one plane (the arm moved in one plane only): move it both up "
            "and down and sideways (elevation and plane of elevation)"
        )
    c = sol[:3]
    r2 = float(sol[3] + c @ c)
    if not r2 > 0.0:
        raise RegistrationError("the positions span no sphere: move the arm through more poses")
    return c + mean, math.sqrt(r2)


def _spread(directions: np.ndarray) -> tuple[tuple[float, float], float]:
    """((major, minor) principal angular standard deviations, largest angle from the mean), deg, of unit vectors
    (n, 3), in the tangent plane at their mean (log map)."""
    m = directions.mean(axis=0)
    norm = float(np.linalg.norm(m))
    if norm < 1e-9:  # spread all around: as wide as it gets
        return (90.0, 90.0), 180.0
    m /= norm
    cos = np.clip(directions @ m, -1.0, 1.0)
    theta = np.arccos(cos)  # (n,) rad
    tangent = directions - cos[:, None] * m  # (n, 3)
    length = np.linalg.norm(tangent, axis=1)
    scale = np.divide(theta, length, out=np.zeros_like(theta), where=length > 1e-12)
    log = tangent * scale[:, None]  # (n, 3), in the plane normal to m
    cov = np.cov(log.T) if len(log) > 1 else np.zeros((3, 3))
    eig = np.sort(np.clip(np.linalg.eigvalsh(cov), 0.0, None))[::-1]  # the third is ~0 (normal to the plane)
    return (math.degrees(math.sqrt(eig[0])), math.degrees(math.sqrt(eig[1]))), math.degrees(float(theta.max()))


def _amplification(directions: np.ndarray) -> float:
    """sqrt of the largest eigenvalue of the centre block of (J^T J / n)^-1, J the Jacobian of |p - c| - r in
    (c, r): rows [-u_i, -1]. inf when singular."""
    J = np.hstack((-directions, -np.ones((len(directions), 1))))  # (n, 4)
    JtJ = J.T @ J / len(directions)
    try:
        inv = np.linalg.inv(JtJ)
    except np.linalg.LinAlgError:
        return math.inf
    eig = np.linalg.eigvalsh(0.5 * (inv[:3, :3] + inv[:3, :3].T))
    top = float(eig.max())
    return math.sqrt(top) if math.isfinite(top) and top > 0.0 else math.inf


def _check_motion(
    points_m: np.ndarray, centre_m: np.ndarray, radius_m: float
) -> tuple[tuple[float, float], float, float, np.ndarray]:
    """(spread_deg, coverage_deg, amplification, directions (k, 3)) of the points seen from a centre, or
    RegistrationError for too little motion or a radius that is no upper arm."""
    directions = (points_m - centre_m) / np.linalg.norm(points_m - centre_m, axis=1)[:, None]  # (k, 3)
    spread, coverage = _spread(directions)
    amplification = _amplification(directions)
    measured = {"spread_major_deg": spread[0], "spread_minor_deg": spread[1], "amplification": amplification,
                "radius_m": radius_m, "n_points": float(len(points_m))}  # fmt: skip
    if spread[1] < MIN_SPREAD_DEG or not amplification <= MAX_AMPLIFICATION:
        raise RegistrationError(
            f"too little motion: the elbow directions spread {spread[0]:.1f} x {spread[1]:.1f} deg (standard "
            f"deviations; at least {MIN_SPREAD_DEG:g} deg in both directions needed), a centre error "
            f"{amplification:.3g} times the point error (at most {MAX_AMPLIFICATION:g}): move the arm both up and "
            "down and sideways (elevation and plane of elevation)",
            measured,
        )
    low, high = UPPER_ARM_LENGTH_M
    if not low <= radius_m <= high:
        raise RegistrationError(
            f"the fitted upper-arm length {radius_m:.3f} m is no upper arm ({low:g}..{high:g} m): the elbow did not "
            "move on a sphere about the shoulder (the shoulder moved, or the brace slipped)",
            measured,
        )
    return spread, coverage, amplification, directions


def fit_sphere(points_m: object, min_spacing_m: float = MIN_SPACING_M) -> SphereFit:
    """The sphere through elbow positions points_m (n, 3) m (in path order): see the module docstring.
    RegistrationError for non-finite input, too few points, too little motion, or a radius that is no upper arm
    (outside controller.body_size.UPPER_ARM_LENGTH_M)."""
    try:
        p = np.asarray(points_m, dtype=float)
    except (TypeError, ValueError) as exc:
        raise RegistrationError(f"points_m must be (n, 3) numbers in m: {exc}") from exc
    if p.ndim != 2 or p.shape[1] != 3:
        raise RegistrationError(f"points_m must have shape (n, 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise RegistrationError("points_m must be finite (a position is NaN or infinite)")
    if not (math.isfinite(min_spacing_m) and min_spacing_m >= 0.0):
        raise RegistrationError(f"min_spacing_m must be finite and >= 0, got {min_spacing_m!r}")
    kept = thin_path(p, min_spacing_m)
    if len(kept) < MIN_POINTS:
        path_m = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0
        raise RegistrationError(
            f"too little motion: the elbow moved {100 * path_m:.1f} cm ({len(kept)} points {1000 * min_spacing_m:g} mm "
            f"apart); at least {MIN_POINTS} are needed: move the arm through more poses",
            {"path_m": path_m, "n_points": float(len(kept))},
        )
    c0, r0 = algebraic_sphere(kept)
    _check_motion(kept, c0, r0)  # before refining: a degenerate set has no geometric fit to converge to

    def residuals(x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(kept - x[:3], axis=1) - x[3]

    sol = least_squares(residuals, np.append(c0, r0), loss="soft_l1", f_scale=ROBUST_SCALE_M, x_scale=0.1)
    if not (sol.success and np.isfinite(sol.x).all()):
        raise RegistrationError(f"the sphere fit did not converge: {sol.message}")
    centre, radius = sol.x[:3].copy(), float(abs(sol.x[3]))
    res = np.linalg.norm(kept - centre, axis=1) - radius  # (k,)
    spread, coverage, amplification, _ = _check_motion(kept, centre, radius)
    rms = float(np.sqrt(np.mean(res * res)))
    uncertainty = amplification * rms
    reasons = []
    if rms > GOOD_RMS_M:
        reasons.append(f"residual RMS {1000 * rms:.1f} mm > {1000 * GOOD_RMS_M:g} mm (the shoulder or the brace moved)")
    if uncertainty > GOOD_UNCERTAINTY_M:
        reasons.append(
            f"centre uncertainty {1000 * uncertainty:.1f} mm > {1000 * GOOD_UNCERTAINTY_M:g} mm (amplification "
            f"{amplification:.1f}: move the arm through wider poses)"
        )
    centre.setflags(write=False)
    return SphereFit(
        centre_m=centre,
        radius_m=radius,
        rms_m=rms,
        max_residual_m=float(np.max(np.abs(res))),
        n_points=len(kept),
        n_samples=len(p),
        spread_deg=spread,
        coverage_deg=coverage,
        amplification=amplification,
        uncertainty_m=uncertainty,
        verdict="poor" if reasons else "good",
        reasons=tuple(reasons),
    )
