"""The shoulder registration's sphere fit (controller.registration): the centre back from points on a known
sphere, invariance under rigid transforms, and a clear refusal when the arm moved too little."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.registration import (
    GOOD_UNCERTAINTY_M,
    MIN_POINTS,
    RegistrationError,
    algebraic_sphere,
    fit_sphere,
    thin_path,
)
from controller.rotations import rot_x, rot_z


def cap_points(
    rng: np.random.Generator, centre: np.ndarray, radius: float, axis: np.ndarray, half_angle_deg: float, n: int
) -> np.ndarray:
    """(n, 3) points uniform on the spherical cap of half_angle_deg about the unit `axis`."""
    cos = rng.uniform(math.cos(math.radians(half_angle_deg)), 1.0, n)
    phi = rng.uniform(0.0, 2 * math.pi, n)
    sin = np.sqrt(1.0 - cos**2)
    local = np.stack((sin * np.cos(phi), sin * np.sin(phi), cos), axis=1)  # about +z
    a = axis / np.linalg.norm(axis)
    # a rotation taking +z to a (Rodrigues about z x a)
    v, c = np.cross([0.0, 0.0, 1.0], a), float(a[2])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    R = np.eye(3) + K + K @ K / (1.0 + c) if c > -0.999999 else np.diag([1.0, -1.0, -1.0])
    return centre + radius * local @ R.T


vectors = st.tuples(*[st.floats(-1.0, 1.0) for _ in range(3)]).filter(lambda v: math.hypot(*v) > 0.1)


@settings(max_examples=60)
@given(
    centre=st.tuples(*[st.floats(-1.0, 1.0) for _ in range(3)]),
    radius=st.floats(0.2, 0.45),
    axis=vectors,
    half_angle=st.floats(45.0, 90.0),
    noise=st.floats(0.0, 0.001),
    seed=st.integers(0, 2**31),
)
def test_points_on_a_known_sphere_with_noise_give_its_centre_and_radius_back(
    centre: tuple[float, float, float], radius: float, axis: tuple[float, ...], half_angle: float, noise: float,
    seed: int,
) -> None:  # fmt: skip
    rng = np.random.default_rng(seed)
    c = np.array(centre)
    p = cap_points(rng, c, radius, np.array(axis), half_angle, 400) + rng.normal(0.0, noise, (400, 3))
    fit = fit_sphere(p, min_spacing_m=0.0)
    # independent noise: the centre's error is about amplification * noise / sqrt(n), well below 2 mm here
    assert np.linalg.norm(fit.centre_m - c) <= 0.002
    assert abs(fit.radius_m - radius) <= 0.002
    assert fit.rms_m <= 2.0 * noise + 1e-9
    assert fit.amplification >= 1.0 and fit.uncertainty_m == pytest.approx(fit.amplification * fit.rms_m)
    if noise < 1e-4:
        assert fit.verdict == "good" and not fit.reasons


@settings(max_examples=40)
@given(
    yaw=st.floats(-math.pi, math.pi),
    tilt=st.floats(-math.pi, math.pi),
    shift=st.tuples(*[st.floats(-2.0, 2.0) for _ in range(3)]),
    seed=st.integers(0, 2**31),
)
def test_the_fit_moves_with_the_points_and_back(
    yaw: float, tilt: float, shift: tuple[float, float, float], seed: int
) -> None:
    """A rigid transform of the points transforms the centre the same way and keeps every other figure; the
    inverse transform of the new centre gives the first one back."""
    rng = np.random.default_rng(seed)
    p = cap_points(rng, np.array([0.1, 0.9, 0.8]), 0.3, np.array([0.2, -0.3, -1.0]), 60.0, 300)
    p += rng.normal(0.0, 0.0005, p.shape)
    R, t = rot_z(yaw) @ rot_x(tilt), np.array(shift)
    a, b = fit_sphere(p), fit_sphere(p @ R.T + t)
    np.testing.assert_allclose(b.centre_m, R @ a.centre_m + t, atol=1e-6)
    np.testing.assert_allclose(R.T @ (b.centre_m - t), a.centre_m, atol=1e-6)
    assert b.radius_m == pytest.approx(a.radius_m, abs=1e-6) and b.rms_m == pytest.approx(a.rms_m, abs=1e-7)
    assert b.spread_deg == pytest.approx(a.spread_deg, abs=1e-4) and b.n_points == a.n_points
    assert b.amplification == pytest.approx(a.amplification, rel=1e-5)


def test_the_algebraic_fit_is_exact_on_exact_points() -> None:
    p = cap_points(np.random.default_rng(1), np.array([0.3, -0.2, 1.1]), 0.31, np.array([0.0, 0.0, -1.0]), 50.0, 50)
    c, r = algebraic_sphere(p)
    np.testing.assert_allclose(c, [0.3, -0.2, 1.1], atol=1e-9)
    assert r == pytest.approx(0.31, abs=1e-9)


def test_a_few_slips_of_the_brace_do_not_pull_the_centre() -> None:
    """5 % of the points 3 cm off the sphere (a jerk, the brace slipping): the soft-L1 loss keeps the centre
    within 2 mm, where plain least squares (the algebraic fit) moves it more."""
    rng = np.random.default_rng(2)
    c = np.array([0.0, 0.9, 0.8])
    p = cap_points(rng, c, 0.3, np.array([0.3, 0.0, -1.0]), 55.0, 400) + rng.normal(0.0, 0.0003, (400, 3))
    idx = rng.choice(400, 20, replace=False)
    p[idx] += 0.03 * (p[idx] - c) / np.linalg.norm(p[idx] - c, axis=1)[:, None]
    robust = np.linalg.norm(fit_sphere(p, min_spacing_m=0.0).centre_m - c)
    plain = np.linalg.norm(algebraic_sphere(p)[0] - c)
    assert robust <= 0.002 and robust < plain


def test_systematic_residuals_make_a_poor_verdict_with_its_reason() -> None:
    """The shoulder itself moving (here: 8 mm of radial error that grows with the angle from the cap's axis)
    leaves residuals the verdict reports."""
    rng = np.random.default_rng(3)
    c = np.array([0.0, 0.9, 0.8])
    p = cap_points(rng, c, 0.3, np.array([0.0, 0.0, -1.0]), 50.0, 400)
    r = p - c
    angle = np.arccos(np.clip(-r[:, 2] / 0.3, -1, 1))
    p = c + r * (1.0 + 0.008 / 0.3 * np.sin(3 * angle))[:, None]
    fit = fit_sphere(p)
    assert fit.verdict == "poor" and fit.uncertainty_m > GOOD_UNCERTAINTY_M
    assert any("centre uncertainty" in reason for reason in fit.reasons)


def test_motion_in_one_plane_is_refused_with_what_to_do() -> None:
    """Only elevation in one plane: the elbow moves on a circle, which fits a line of spheres."""
    c, L = np.array([0.0, 0.9, 0.8]), 0.3
    se = np.radians(np.linspace(10.0, 110.0, 300))
    p = c + L * np.stack((np.sin(se), np.zeros_like(se), -np.cos(se)), axis=1)
    with pytest.raises(RegistrationError, match=r"too little motion.*sideways") as info:
        fit_sphere(p + np.random.default_rng(4).normal(0.0, 0.0002, p.shape))
    assert info.value.measured["spread_minor_deg"] < 5.0


def test_a_small_patch_of_the_sphere_is_refused() -> None:
    p = cap_points(np.random.default_rng(5), np.array([0.0, 0.9, 0.8]), 0.3, np.array([0.0, 0.0, -1.0]), 8.0, 400)
    with pytest.raises(RegistrationError, match="too little motion"):
        fit_sphere(p, min_spacing_m=0.0)


def test_an_arm_at_rest_is_refused() -> None:
    """A therapist who did not move the arm: thousands of samples within 1 mm of one pose."""
    p = np.array([0.1, 0.9, 0.5]) + np.random.default_rng(6).normal(0.0, 0.0002, (5000, 3))
    with pytest.raises(RegistrationError, match=rf"too little motion.*at least {MIN_POINTS}"):
        fit_sphere(p)


def test_a_sphere_that_is_no_upper_arm_is_refused() -> None:
    p = cap_points(np.random.default_rng(7), np.zeros(3), 0.9, np.array([0.0, 0.0, -1.0]), 60.0, 300)
    with pytest.raises(RegistrationError, match="no upper arm"):
        fit_sphere(p)


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (np.full((100, 3), np.nan), "finite"),
        (np.zeros((100, 2)), "shape"),
        ([["a", "b", "c"]], "numbers"),
    ],
)
def test_bad_input_is_refused(points: object, match: str) -> None:
    with pytest.raises(RegistrationError, match=match):
        fit_sphere(points)


def test_thinning_keeps_one_point_per_spacing_in_order() -> None:
    path = np.zeros((1000, 3))
    path[:, 0] = np.linspace(0.0, 0.1, 1000)  # 10 cm in 0.1 mm steps
    kept = thin_path(path, 0.002)
    assert len(kept) == 50 and np.all(np.diff(kept[:, 0]) >= 0.002 - 1e-12)


@pytest.mark.parametrize(("half_angle", "expected"), [(180.0, math.sqrt(3.0)), (90.0, math.sqrt(12.0))])
def test_the_amplification_matches_its_closed_form(half_angle: float, expected: float) -> None:
    """For directions uniform on the whole sphere J^T J / n = diag(1/3, 1/3, 1/3, 1), so the centre block of its
    inverse is 3 I; on a hemisphere about z the (c_z, r) block [[1/3, 1/2], [1/2, 1]] has the inverse's c_z entry
    12. A point error of 1 mm that follows the pose can move the centre by sqrt(3) and sqrt(12) mm."""
    rng = np.random.default_rng(8)
    p = cap_points(rng, np.array([0.0, 0.9, 0.8]), 0.3, np.array([0.0, 0.0, 1.0]), half_angle, 200_000)
    assert fit_sphere(p, min_spacing_m=0.0).amplification == pytest.approx(expected, rel=0.02)


@settings(max_examples=40)
@given(
    half_angle=st.floats(40.0, 90.0),
    eps=st.floats(0.0002, 0.002),
    k=st.tuples(*[st.floats(-4.0, 4.0) for _ in range(3)]),
    phase=st.floats(0.0, 2 * math.pi),
    seed=st.integers(0, 2**31),
)
def test_a_pose_dependent_error_moves_the_centre_at_most_amplification_times_its_rms(
    half_angle: float, eps: float, k: tuple[float, float, float], phase: float, seed: int
) -> None:
    """The amplification's meaning (to first order): a radial error delta(u) that follows the pose (the shoulder
    moving with elevation, a brace that sits differently) moves the centre by at most amplification x rms(delta)."""
    rng = np.random.default_rng(seed)
    c, r = np.array([0.0, 0.9, 0.8]), 0.3
    u = (cap_points(rng, c, r, np.array([0.2, 0.1, -1.0]), half_angle, 400) - c) / r
    delta = eps * np.sin(u @ np.array(k) + phase)  # (400,) m
    fit = fit_sphere(c + (r + delta)[:, None] * u, min_spacing_m=0.0)
    rms_delta = float(np.sqrt(np.mean(delta**2)))
    assert np.linalg.norm(fit.centre_m - c) <= 1.2 * fit.amplification * rms_delta + 1e-7
