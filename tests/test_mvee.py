"""Minimum-volume enclosing ellipse: containment is exact, the area is near the optimum, known cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from controller.errors import ZoneError
from controller.zones import mvee


def area(A: np.ndarray) -> float:
    return math.pi / math.sqrt(np.linalg.det(A))


points = arrays(np.float64, st.tuples(st.integers(3, 60), st.just(2)), elements=st.floats(-100, 100))


@settings(max_examples=150, deadline=None)
@given(points)
def test_every_point_is_enclosed(P: np.ndarray) -> None:
    try:
        fit = mvee(P)
    except ZoneError:
        return  # collinear or coincident: no area to enclose (tested below)
    d = P - fit.center
    assert np.max(np.einsum("ni,ij,nj->n", d, fit.A, d)) <= 1.0 + 1e-9


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_area_is_within_a_fraction_of_a_percent_of_the_optimum(seed: int) -> None:
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(rng.integers(5, 200), 2)) * rng.uniform(0.5, 20, size=2)
    fast = mvee(P)
    precise = mvee(P, tol=1e-10, max_iter=200_000)
    assert area(fast.A) <= area(precise.A) * 1.005
    assert area(fast.A) >= area(precise.A) * (1 - 1e-6)  # cannot beat the optimum


def test_square_gives_its_circumscribed_circle() -> None:
    fit = mvee(np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]]))
    assert np.allclose(fit.center, 0.0, atol=1e-9)
    assert np.allclose(fit.A, np.eye(2) / 2.0, atol=1e-6)


def test_points_on_an_ellipse_recover_it() -> None:
    t = np.linspace(0, 2 * math.pi, 50, endpoint=False)
    c, s = math.cos(0.6), math.sin(0.6)
    R = np.array([[c, -s], [s, c]])
    P = (np.stack([7 * np.cos(t), 2 * np.sin(t)], axis=1) @ R.T) + [30.0, 50.0]
    fit = mvee(P, tol=1e-8)
    expected = R @ np.diag([1 / 49, 1 / 4]) @ R.T
    assert np.allclose(fit.center, [30.0, 50.0], atol=1e-4)
    assert np.allclose(fit.A, expected, rtol=1e-3, atol=1e-6)


@pytest.mark.parametrize(
    "P",
    [
        np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
        np.array([[1.0, 1.0]] * 4),
        np.array([[0.0, 0.0], [1.0, 0.0]]),
    ],
)
def test_degenerate_sets_are_rejected(P: np.ndarray) -> None:
    with pytest.raises(ZoneError):
        mvee(P)
