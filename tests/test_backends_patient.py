"""The simulated patient: de Leva anthropometry, the arm's gravity wrench, the bounded intention, scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.backends import SCENARIOS, Intention, arm_gravity_wrench, arm_segments, get_scenario
from controller.backends.patient import GRAVITY, PASSIVE
from controller.errors import BackendError
from controller.shoulder import ShoulderFrame

angles = st.tuples(st.floats(-90, 90), st.floats(-20, 160), st.floats(0, 144)).map(np.array)
rates = st.tuples(*[st.floats(-200, 200)] * 3).map(np.array)


def test_segment_masses_are_de_levas_fractions_of_body_mass() -> None:
    seg = arm_segments(80.0, 0.30)
    assert seg.upper_arm_mass_kg == pytest.approx(0.0271 * 80.0)
    assert seg.forearm_mass_kg == pytest.approx((0.0162 + 0.0061) * 80.0)  # forearm + hand
    assert seg.mass_kg == pytest.approx(0.0494 * 80.0)
    assert seg.upper_arm_com_m == pytest.approx(0.5772 * 0.30)
    assert seg.forearm_length_m / seg.upper_arm_length_m == pytest.approx(268.9 / 281.7)
    # the joint COM lies between the forearm's (45.74 % from the elbow) and the hand's (past the wrist)
    assert 0.4574 * seg.forearm_length_m < seg.forearm_com_m < seg.forearm_length_m
    female = arm_segments(80.0, 0.30, "female")
    assert female.upper_arm_mass_kg == pytest.approx(0.0255 * 80.0)
    # radii of gyration: the long axis has the smallest moment (z for the upper arm, x for the forearm)
    assert seg.inertia_upper[2] < seg.inertia_upper[0] < seg.inertia_upper[1]
    assert seg.inertia_forearm[0] < min(seg.inertia_forearm[1:])


@pytest.mark.parametrize(
    ("args", "match"),
    [((80.0, 0.3, "other"), "sex must be one of"), ((5.0, 0.3), "body_mass_kg"), ((80.0, 300.0), "upper_arm_length_m")],
)
def test_bad_anthropometric_inputs_are_refused(args: tuple, match: str) -> None:
    with pytest.raises(BackendError, match=match):
        arm_segments(*args)


@settings(max_examples=40)
@given(angles)
def test_gravity_wrench_cancels_the_arms_gravity_torques(alpha_deg: np.ndarray) -> None:
    # virtual work: the shoulder torques of F_g equal dV/dalpha, V the arm's potential energy
    seg = arm_segments(75.0, 0.3)
    frame = ShoulderFrame(np.eye(3), np.array([0.0, 0.9, 0.8]), seg.upper_arm_length_m)

    def potential(a_deg: np.ndarray) -> float:
        R, p = frame.ee_pose(a_deg)
        z_upper = p[2] + (seg.upper_arm_length_m - seg.upper_arm_com_m) * R[2, 2]
        z_fore = p[2] + seg.forearm_com_m * R[2, 0]
        return GRAVITY * (seg.upper_arm_mass_kg * z_upper + seg.forearm_mass_kg * z_fore)

    h = 1e-4  # deg
    dV = np.array(
        [(potential(alpha_deg + h * e) - potential(alpha_deg - h * e)) / math.radians(2 * h) for e in np.eye(3)]
    )
    F, M = arm_gravity_wrench(*frame.ee_pose(alpha_deg), seg)
    np.testing.assert_allclose(F, [0.0, 0.0, GRAVITY * seg.mass_kg])
    np.testing.assert_allclose(frame.shoulder_torques(alpha_deg, F, M), dV, atol=1e-5)


@settings(max_examples=200)
@given(angles, angles, rates)
def test_intention_is_bounded(alpha: np.ndarray, target: np.ndarray, dalpha: np.ndarray) -> None:
    tau = Intention().torque(alpha, dalpha, target)
    assert np.linalg.norm(tau) <= 15.0 + 1e-9


@settings(max_examples=200)
@given(angles, angles)
def test_intention_pulls_toward_the_target(alpha: np.ndarray, target: np.ndarray) -> None:
    tau = Intention().torque(alpha, np.zeros(3), target)
    err = target - alpha
    if np.linalg.norm(err) > 1e-6:
        assert float(tau @ err) > 0.0
        np.testing.assert_allclose(np.cross(tau, err), 0.0, atol=1e-9)  # straight at it
    assert not PASSIVE.torque(alpha, np.ones(3), target).any()


def test_intention_is_damped() -> None:
    # moving toward the target fast, the patient brakes
    tau = Intention().torque(np.zeros(3), np.array([0.0, 300.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    assert tau[1] < 0.0


def test_unknown_scenario_lists_the_valid_ones() -> None:
    with pytest.raises(BackendError, match=", ".join(SCENARIOS)):
        get_scenario("exp4")


def test_scenarios_start_on_their_target_and_stay_in_range() -> None:
    t = np.linspace(0.0, 30.0, 301)
    for name in SCENARIOS:
        sc = get_scenario(name)
        np.testing.assert_allclose(sc.start_deg, sc.target(0.0))
        path = np.array([sc.target(x) for x in t])  # (301, 3)
        assert np.all(np.abs(np.diff(path, axis=0)) < 6.0), name  # smooth: < 60 deg/s everywhere
        assert np.all(path[:, 0] >= -90) and np.all(path[:, 0] <= 90)
        assert np.all(path[:, 1] >= -20) and np.all(path[:, 2] >= 0) and np.all(path[:, 2] <= 144)
    assert get_scenario("passive").passive and not get_scenario("exp1").passive
    # the thesis's experiments: tests/test_backends_exercises.py


def test_explore_is_seeded() -> None:
    a, b, c = get_scenario("explore", 1), get_scenario("explore", 1), get_scenario("explore", 2)
    np.testing.assert_array_equal(a.target(12.3), b.target(12.3))
    assert not np.allclose(a.target(12.3), c.target(12.3))
