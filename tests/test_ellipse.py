"""Ellipse geometry: containment, the closest boundary point (fast method against the thesis's Brent
formulation and against brute force), degenerate cases, validation and serialisation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controller.errors import ZoneError
from controller.zones import Ellipse, closest_point_local, local_closest_beta

semi_major = st.floats(0.5, 80.0)
ratio = st.floats(1e-3, 1.0)  # b / a, down to 1000:1 eccentricity
angle = st.floats(-math.pi, math.pi)
coord = st.floats(-150.0, 150.0)


def make(a: float, r: float, ang: float, cx: float = 40.0, cy: float = 60.0) -> Ellipse:
    return Ellipse.from_axes([cx, cy], a, a * r, ang)


def brute_force_distance(e: Ellipse, p: np.ndarray, n: int = 20000) -> float:
    xy = e.boundary(np.linspace(0, 2 * math.pi, n, endpoint=False))
    return float(np.min(np.hypot(*(xy - p).T)))


@settings(max_examples=300, deadline=None)
@given(semi_major, ratio, angle, coord, coord)
def test_fast_method_agrees_with_brent(a: float, r: float, ang: float, px: float, py: float) -> None:
    e = make(a, r, ang)
    p = np.array([px, py])
    fast = e.closest_boundary_point(p)
    brent = e.closest_boundary_point_brent(p)
    assert e.value(fast) == pytest.approx(1.0, abs=1e-9)
    assert np.linalg.norm(p - fast) == pytest.approx(np.linalg.norm(p - brent), abs=1e-9 * a + 1e-12)


@settings(max_examples=150, deadline=None)
@given(semi_major, st.floats(0.05, 1.0), angle, coord, coord)
def test_closest_point_is_the_nearest_boundary_point(a: float, r: float, ang: float, px: float, py: float) -> None:
    e = make(a, r, ang)
    p = np.array([px, py])
    d = float(np.linalg.norm(p - e.closest_boundary_point(p)))
    sampled = brute_force_distance(e, p)
    assert d <= sampled + 1e-9
    assert d >= sampled - (2 * math.pi * a / 20000) ** 2  # the sampling can only be slightly worse


@settings(max_examples=200, deadline=None)
@given(semi_major, ratio, angle, st.floats(-0.99, 0.99), st.floats(-0.99, 0.99))
def test_closest_point_of_inside_point_lies_on_its_normal(a: float, r: float, ang: float, u: float, v: float) -> None:
    e = make(a, r, ang)
    b = a * r
    p = e.from_local(np.array([u * a, v * b * math.sqrt(max(0.0, 1 - u * u))]))
    assume(e.contains(p))
    q = e.closest_boundary_point(p)
    normal = e.A @ (q - e.center)
    cross = normal[0] * (p - q)[1] - normal[1] * (p - q)[0]
    assert abs(cross) <= 1e-7 * np.linalg.norm(normal) * max(1.0, np.linalg.norm(p - q))


def test_degenerate_points() -> None:
    e = Ellipse.from_axes([10.0, 20.0], 8.0, 2.0, 0.0)
    # the centre: nearest boundary points are the minor-axis vertices; we take +minor side
    assert np.allclose(e.closest_boundary_point([10.0, 20.0]), [10.0, 22.0])
    assert np.allclose(e.closest_boundary_point_brent([10.0, 20.0]), [10.0, 22.0])
    # on the major axis beyond the evolute cusp: the vertex
    assert np.allclose(e.closest_boundary_point([17.9, 20.0]), [18.0, 20.0])
    assert np.allclose(e.closest_boundary_point([30.0, 20.0]), [18.0, 20.0])
    # on the minor axis, inside and outside
    assert np.allclose(e.closest_boundary_point([10.0, 21.0]), [10.0, 22.0])
    assert np.allclose(e.closest_boundary_point([10.0, 15.0]), [10.0, 18.0])
    # a circle, any point: along the radius
    c = Ellipse.from_axes([0.0, 0.0], 5.0, 5.0, 0.3)
    assert np.allclose(c.closest_boundary_point([3.0, 4.0]), [3.0, 4.0])
    assert np.allclose(c.closest_boundary_point([0.3, 0.4]), [3.0, 4.0])
    # on the boundary: the point itself
    q = e.boundary(0.7)
    assert np.allclose(e.closest_boundary_point(q), q)


def test_very_eccentric_ellipse() -> None:
    e = Ellipse.from_axes([0.0, 0.0], 100.0, 0.01, 0.4)
    for local in ([50.0, 0.001], [-99.0, -0.0005], [0.0, 0.0], [120.0, 3.0], [1e-6, 1e-9]):
        p = e.from_local(np.array(local))
        q = e.closest_boundary_point(p)
        assert np.all(np.isfinite(q))
        assert e.value(q) == pytest.approx(1.0, abs=1e-8)
        assert np.linalg.norm(p - q) <= brute_force_distance(e, p, 200000) + 1e-9


def test_containment_is_strict() -> None:
    e = Ellipse.from_axes([0.0, 0.0], 4.0, 2.0, 0.5)
    assert e.contains([0.0, 0.0])
    assert not e.contains(e.boundary(1.0) * 1.000001)
    assert not e.contains([10.0, 0.0])


@given(semi_major, ratio, st.floats(-math.pi / 2 + 1e-3, math.pi / 2))
def test_axes_round_trip(a: float, r: float, ang: float) -> None:
    assume(r < 0.999)  # a circle has no defined angle
    e = make(a, r, ang)
    assert e.semi_axes == pytest.approx((a, a * r), rel=1e-9)
    back = Ellipse.from_axes(e.center, *e.semi_axes, e.angle)
    assert np.allclose(back.A, e.A, rtol=1e-9, atol=1e-15)
    assert math.cos(2 * (e.angle - ang)) == pytest.approx(1.0, abs=1e-7)  # same axis, up to pi


def test_dict_round_trip_is_exact() -> None:
    e = make(12.3, 0.4, 1.1)
    back = Ellipse.from_dict(e.to_dict())
    assert np.array_equal(back.center, e.center) and np.array_equal(back.A, e.A)


@pytest.mark.parametrize(
    ("center", "A", "message"),
    [
        ([0.0, float("nan")], [[1.0, 0.0], [0.0, 1.0]], "center"),
        ([0.0, 0.0], [[1.0, 0.0], [0.0, -1.0]], "positive definite"),
        ([0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]], "symmetric"),
        ([0.0, 0.0], [[1.0, 0.0, 0.0]], "2x2"),
    ],
)
def test_invalid_ellipses_are_rejected(center: list[float], A: list[list[float]], message: str) -> None:
    with pytest.raises(ZoneError, match=message):
        Ellipse(np.array(center), np.array(A))


@settings(max_examples=100, deadline=None)
@given(semi_major, st.floats(0.05, 1.0), st.floats(-0.9, 0.9), st.floats(-0.9, 0.9))
def test_local_tracking_from_the_global_solution_stays_there(a: float, r: float, u: float, v: float) -> None:
    b = a * r
    x, y = u * a, v * b
    fx, fy = closest_point_local(a, b, x, y)
    beta0 = math.atan2(fy / b, fx / a)
    beta = local_closest_beta(a, b, x, y, beta0)
    assert beta is not None
    assert math.hypot(a * math.cos(beta) - fx, b * math.sin(beta) - fy) <= 1e-7 * a
