"""The simulated patient: the bounded intention and the scenarios (the arm model: tests/test_arm.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.backends import SCENARIOS, Intention, get_scenario
from controller.backends.patient import PASSIVE
from controller.errors import BackendError

angles = st.tuples(st.floats(-90, 90), st.floats(-20, 160), st.floats(0, 144)).map(np.array)
rates = st.tuples(*[st.floats(-200, 200)] * 3).map(np.array)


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
