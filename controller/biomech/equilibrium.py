"""Vectorised static equilibrium of OpenSim's Millard2012EquilibriumMuscle: path lengths -> tendon strain.

Contract: MillardEquilibrium(muscles) reads every muscle's properties and curves once (each must be a
Millard2012EquilibriumMuscle with an elastic tendon and activation dynamics; `unsupported(muscles)` names the
ones that are not). solve(path_length_m (n, n_muscles), activation) -> Equilibrium(strain_percent (n, n_muscles),
ok (n, n_muscles)): the tendon strain in percent that OpenSim's `Model.equilibrateMuscles` followed by
`Muscle.getTendonStrain` gives at those path lengths (m) and that activation (0..1, clamped like OpenSim to
[minimum_activation, 1]) at zero path speed; ok is False where OpenSim would raise MuscleCannotEquilibrate
(200 iterations without convergence, fibre not at its lower bound) or the result is not finite.

What it solves (OpenSim 4.6, Millard2012EquilibriumMuscle::computeFiberEquilibrium at zero speed, i.e.
estimateMuscleFiberState with a static solution): the fibre length lce (m) with
    f_iso (a f_L(lce / l_opt) + f_PE(lce / l_opt)) cos(phi) = f_iso f_T((L - lce cos(phi)) / l_slack)
(fibre velocity 0, so the force-velocity multiplier is 1 and the damping force 0), pennation phi from the fixed
width parallelogram (sin(phi) = l_opt sin(phi_opt) / lce, up to the maximum pennation angle), lce >= the
muscle's minimum fibre length (the larger of the active-force-length curve's minimum active length and the
minimum pennated length). It takes OpenSim's own steps: the same start (tendon at 1.01 x slack), Newton steps
with step halving until |error| decreases, the same tolerance (1e-8 f_iso) and limit (200 iterations), and a
fibre clamped at its lower bound is kept there (a slack tendon: negative strain, as OpenSim reports). Taking the
same steps, not just any root finder, matters where the tolerance band is wide in strain (a nearly slack tendon
on the active curve's toe): there, where OpenSim stops is the answer. Strain = (L - lce cos(phi)) / l_slack - 1.

Curves: each distinct curve (by its properties) is tabulated from OpenSim's own calcValue / calcDerivative
at TABLE_NODES points over its domain and evaluated by cubic Hermite interpolation; outside the domain the
Millard curves are linear, and so is the extrapolation. Written here instead of calling the curves per pose
because the point is speed: one numpy pass over every pose and muscle replaces ~100 Python-to-C++ calls per
pose; the tests hold it to OpenSim's own equilibrium (tests/test_biomech_equilibrium.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import opensim as osim
from numpy.typing import NDArray

TABLE_NODES = 16001  # per curve; the Hermite error falls as (domain / nodes)^4: 1e-11 % strain at 16001, 2e-9 % at 4001
MAX_ITERATIONS = 200  # OpenSim's
SIGNIFICANT_REAL = float(np.finfo(float).eps) ** 0.875  # SimTK::SignificantReal
SQRT_EPS = math.sqrt(float(np.finfo(float).eps))  # SimTK::SqrtEps
EPS = float(np.finfo(float).eps)
FloatArray = NDArray[np.float64]


class _Muscles(NamedTuple):
    """Per-element muscle constants (each (k,), one element per pose and muscle)."""

    fiso: FloatArray  # max isometric force, N
    ofl: FloatArray  # optimal fibre length, m
    tsl: FloatArray  # tendon slack length, m
    h: FloatArray  # pennation parallelogram height, m
    lmin: FloatArray  # the muscle's minimum fibre length (its clamp), m
    pen_lmin: FloatArray  # the pennation model's minimum fibre length, m
    pen_lmin_at: FloatArray  # ... along the tendon, m
    sin_max: FloatArray  # sin(maximum pennation angle)
    max_pen: FloatArray  # maximum pennation angle, rad
    pennated: FloatArray  # 1 if the optimal pennation angle is above Eps, else 0
    a: FloatArray  # activation, clamped to [minimum_activation, 1]
    fal: NDArray[np.intp]  # table ids: active force-length, passive force-length, tendon force-length
    fpe: NDArray[np.intp]
    fse: NDArray[np.intp]

    def take(self, k: NDArray[np.intp]) -> _Muscles:
        return _Muscles._make(v[k] for v in self)


class Equilibrium(NamedTuple):
    strain_percent: FloatArray  # (n, n_muscles) tendon strain, percent
    ok: NDArray[np.bool_]  # (n, n_muscles) False where OpenSim would fail to equilibrate


def unsupported(muscles: Sequence[Any]) -> list[str]:
    """Names (with the reason) of the muscles this solver does not cover; empty if it covers them all."""
    out = []
    for m in muscles:
        mm = osim.Millard2012EquilibriumMuscle.safeDownCast(m)
        if mm is None:
            out.append(f"{m.getName()} ({m.getConcreteClassName()}, not Millard2012EquilibriumMuscle)")
        elif mm.get_ignore_tendon_compliance():
            out.append(f"{m.getName()} (rigid tendon)")
        elif mm.get_ignore_activation_dynamics():
            out.append(f"{m.getName()} (activation dynamics ignored)")
    return out


class _Tables:
    """Every distinct curve's nodes, concatenated: x0, step and offset per curve; values y and slopes dy."""

    def __init__(self) -> None:
        self._index: dict[tuple[str, ...], int] = {}
        self.x0: list[float] = []
        self.step: list[float] = []
        self.offset: list[int] = []
        self._y: list[FloatArray] = []
        self._dy: list[FloatArray] = []

    def add(self, curve: Any) -> int:
        """The table id of an OpenSim curve object (a new table unless one with the same properties exists)."""
        props = (curve.getPropertyByIndex(i).toString() for i in range(curve.getNumProperties()))
        key = (curve.getConcreteClassName(), *props)
        if key in self._index:
            return self._index[key]
        domain = curve.getCurveDomain()
        lo, hi = domain.get(0), domain.get(1)
        x = np.linspace(lo, hi, TABLE_NODES)
        self._y.append(np.array([curve.calcValue(float(v)) for v in x]))
        self._dy.append(np.array([curve.calcDerivative(float(v), 1) for v in x]))
        self.offset.append(sum(len(y) for y in self._y[:-1]))
        self.x0.append(lo)
        self.step.append((hi - lo) / (TABLE_NODES - 1))
        self._index[key] = len(self.x0) - 1
        return self._index[key]

    def freeze(self) -> None:
        """Concatenate the tables into the arrays _hermite reads."""
        self.y, self.dy = np.concatenate(self._y), np.concatenate(self._dy)  # (n_nodes_total,)
        self.x0_a, self.step_a = np.array(self.x0), np.array(self.step)  # (n_curves,)
        self.offset_a = np.array(self.offset, dtype=np.intp)


def _hermite(tables: _Tables, ids: NDArray[np.intp], x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Value and slope of curve ids[i] at x[i] (cubic Hermite inside the domain, linear outside)."""
    x0, step, off = tables.x0_a[ids], tables.step_a[ids], tables.offset_a[ids]
    u = (x - x0) / step
    i = np.clip(np.floor(u), 0, TABLE_NODES - 2).astype(np.intp)
    t = u - i
    j = off + i
    y0, y1, d0, d1 = tables.y[j], tables.y[j + 1], tables.dy[j] * step, tables.dy[j + 1] * step
    t2 = t * t
    t3 = t2 * t
    value = (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * d0 + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * d1
    slope = ((6 * t2 - 6 * t) * y0 + (3 * t2 - 4 * t + 1) * d0 + (-6 * t2 + 6 * t) * y1 + (3 * t2 - 2 * t) * d1) / step
    below, above = t < 0.0, t > 1.0  # outside the domain: the curve's linear extension
    value = np.where(below, y0 + d0 * t, np.where(above, y1 + d1 * (t - 1.0), value))
    slope = np.where(below, d0 / step, np.where(above, d1 / step, slope))
    return value, slope


class MillardEquilibrium:
    """Static fibre-tendon equilibrium of a list of Millard muscles (see the module docstring)."""

    def __init__(self, muscles: Sequence[Any]) -> None:
        bad = unsupported(muscles)
        if bad:
            raise ValueError(f"not covered by the vectorised equilibrium: {bad}")
        self.names = tuple(m.getName() for m in muscles)
        tables = _Tables()
        rows = []
        for m in muscles:
            mm = osim.Millard2012EquilibriumMuscle.safeDownCast(m)
            pen = mm.getPennationModel()
            max_pen = pen.get_maximum_pennation_angle()
            rows.append(
                (
                    mm.getMaxIsometricForce(),  # N
                    mm.getOptimalFiberLength(),  # m
                    mm.getTendonSlackLength(),  # m
                    pen.getParallelogramHeight(),  # m
                    mm.getMinimumFiberLength(),  # m, the muscle's clamp
                    pen.getMinimumFiberLength(),  # m, the pennation model's own bound
                    pen.getMinimumFiberLengthAlongTendon(),  # m
                    math.sin(max_pen),
                    max_pen,  # rad
                    1.0 if mm.getPennationAngleAtOptimalFiberLength() > EPS else 0.0,  # pennated at all
                    mm.getMinimumActivation(),
                    tables.add(mm.getActiveForceLengthCurve()),
                    tables.add(mm.getFiberForceLengthCurve()),
                    tables.add(mm.getTendonForceLengthCurve()),
                )
            )
        tables.freeze()
        self._tables = tables
        p = np.array(rows)  # (n_muscles, 14)
        self._p = p[:, :11]  # the _Muscles constants in order, minimum activation last
        self._curves = p[:, 11:].astype(np.intp)  # (n_muscles, 3) fal, fpe, fse table ids

    def solve(self, path_length_m: FloatArray, activation: float) -> Equilibrium:
        """Tendon strain (percent) and success at path lengths (n, n_muscles) in m, one activation (0..1)."""
        L = np.asarray(path_length_m, dtype=float)
        shape = L.shape
        n_m = len(self.names)
        if shape[-1] != n_m:
            raise ValueError(f"path lengths have {shape[-1]} muscles, expected {n_m}")
        L = L.reshape(-1, n_m)
        const = [np.broadcast_to(self._p[:, c], L.shape).ravel() for c in range(10)]
        a = np.clip(activation, np.broadcast_to(self._p[:, 10], L.shape).ravel(), 1.0)
        ids = [np.broadcast_to(self._curves[:, c], L.shape).ravel() for c in range(3)]
        strain, ok = _solve(self._tables, L.ravel(), _Muscles._make([*const, a, *ids]))
        return Equilibrium(100.0 * strain.reshape(shape), ok.reshape(shape))


def _pennation(lce: FloatArray, m: _Muscles) -> FloatArray:
    """MuscleFixedWidthPennationModel::calcPennationAngle, rad."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = m.h / lce
        phi = np.where((lce > m.pen_lmin) & (s < m.sin_max), np.arcsin(np.minimum(s, 1.0)), m.max_pen)
    return np.where(m.pennated > 0, phi, 0.0)


def _error(tables: _Tables, ml: FloatArray, lce: FloatArray, m: _Muscles) -> tuple[FloatArray, FloatArray]:
    """The force error (N, fibre along the tendon minus tendon) at fibre lengths lce (m), and its derivative
    with respect to lce (N/m), as OpenSim's partials give it."""
    phi = _pennation(lce, m)
    cos, sin = np.cos(phi), np.sin(phi)
    lce_n = lce / m.ofl
    fal, dfal = _hermite(tables, m.fal, lce_n)
    fpe, dfpe = _hermite(tables, m.fpe, lce_n)
    fse, dfse = _hermite(tables, m.fse, (ml - lce * cos) / m.tsl)
    fm = m.fiso * (m.a * fal + fpe)  # fibre force, N (velocity 0: f_V = 1, no damping force)
    with np.errstate(divide="ignore", invalid="ignore"):
        dphi = np.where(m.h > 0, -m.h / (lce * lce) / np.sqrt(1.0 - (m.h * m.h) / (lce * lce)), 0.0)
    dfm_at = m.fiso * (m.a * dfal + dfpe) / m.ofl * cos + fm * (-sin * dphi)
    dft = dfse * m.fiso / m.tsl * (-cos + lce * sin * dphi)
    return fm * cos - fse * m.fiso, dfm_at - dft


def _solve(tables: _Tables, ml: FloatArray, m: _Muscles) -> tuple[FloatArray, NDArray[np.bool_]]:
    """estimateMuscleFiberState (static) on flat arrays of path lengths ml (m): tendon strain and success."""
    tol = np.maximum(1e-8 * m.fiso, SIGNIFICANT_REAL * 10)
    # start: tendon at 1.01 x slack (MuscleFixedWidthPennationModel::calcFiberLength), then the muscle's clamp
    lce_at = ml - 1.01 * m.tsl
    lce = np.maximum(np.where(lce_at >= m.pen_lmin_at, np.sqrt(m.h * m.h + lce_at * lce_at), m.pen_lmin), m.lmin)
    ferr, dferr = _error(tables, ml, lce, m)
    iters = np.zeros(ml.size, dtype=np.intp)
    active = np.flatnonzero(np.abs(ferr) > tol)
    while active.size:  # Newton steps on the elements not yet within tolerance
        k, mk = active, m.take(active)
        ferr_prev, lce_prev, slope = ferr[k], lce[k], dferr[k]
        step = np.ones(k.size)
        new_lce, new_err = lce_prev.copy(), ferr_prev.copy()
        search = np.arange(k.size)  # line search: halve the step until |error| decreases
        while search.size:
            h = step[search]
            with np.errstate(divide="ignore", invalid="ignore"):
                delta = -h * ferr_prev[search] / slope[search]
            stalled = ~(np.abs(delta) > SIGNIFICANT_REAL)  # OpenSim then steps SqrtEps the other way, once
            trial = np.where(stalled, lce_prev[search] - np.sign(delta) * SQRT_EPS, lce_prev[search] + delta)
            h = np.where(stalled, 0.0, h)
            trial = np.maximum(trial, mk.lmin[search])
            err, _ = _error(tables, ml[k[search]], trial, mk.take(search))
            new_lce[search], new_err[search] = trial, err
            step[search] = 0.5 * h
            again = (h > SQRT_EPS) & (np.abs(err) >= np.abs(ferr_prev[search]))  # while (|ferr| >= |ferrPrev|)
            search = search[again]
        lce[k] = new_lce
        ferr[k], dferr[k] = _error(tables, ml[k], new_lce, mk)
        iters[k] += 1
        active = k[(np.abs(ferr[k]) > tol[k]) & (iters[k] < MAX_ITERATIONS)]
    converged = np.abs(ferr) < tol
    at_bound = lce <= m.lmin
    lce = np.where(at_bound, m.lmin, lce)  # isFiberStateClamped (converged) or Warning_FiberAtLowerBound
    strain = (ml - lce * np.cos(_pennation(lce, m))) / m.tsl - 1.0
    ok = (converged | at_bound) & np.isfinite(strain)  # otherwise OpenSim raises MuscleCannotEquilibrate
    return np.where(ok, strain, np.nan), ok
