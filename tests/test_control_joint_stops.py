"""The soft end stops (controller.control.joint_stops): no torque away from the limits; near one, a bounded push
away from it, continuous in the joint position and damped both ways; faded in after a reset; and in closed loop on
the stand-in, exp1 (the thesis's experiment 1, where the demo placement drove A7 and A5 past their limits) keeps
every joint off its limits with them, and does not without them."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError
from test_control_session import config as session_config

from controller.control.config import SessionConfig
from controller.control.joint_stops import JointStopError, JointStops, JointStopsConfig
from controller.control.log_reader import read_log
from controller.control.safe_state import Hold
from controller.control.session import build_controller, run_session
from controller.errors import ControllerError
from controller.maps import StrainMapSet
from controller.robot.description import Q_LOWER, Q_UPPER, TAU_MAX
from controller.robot.model import RobotModel

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"
DEFAULT = JointStopsConfig()
MARGIN = math.radians(DEFAULT.margin_deg)
CAP = DEFAULT.torque_fraction * TAU_MAX
DT = 0.002


def ramped(config: JointStopsConfig = DEFAULT) -> JointStops:
    """Stops past their start ramp (the fade-in after reset is tested on its own)."""
    stops = JointStops(Q_LOWER, Q_UPPER, TAU_MAX, config, DT)
    for _ in range(int(config.start_ramp_s / DT) + 1):
        stops(np.zeros(7), np.zeros(7))
    return stops


clear_of_limits = st.tuples(*[st.floats(0.0, 1.0)] * 7).map(
    lambda u: Q_LOWER + MARGIN * 1.001 + np.array(u) * (Q_UPPER - Q_LOWER - 2.002 * MARGIN)
)
speeds = st.tuples(*[st.floats(-3.0, 3.0)] * 7).map(np.array)  # rad/s, beyond the rated wrist speeds


@settings(max_examples=200)
@given(clear_of_limits, speeds)
def test_away_from_every_limit_the_stops_add_nothing(q: np.ndarray, dq: np.ndarray) -> None:
    assert np.array_equal(ramped()(q, dq), np.zeros(7))


def _near(q: np.ndarray, i: int, upper: bool, distance: float) -> np.ndarray:
    q = q.copy()
    q[i] = Q_UPPER[i] - distance if upper else Q_LOWER[i] + distance
    return q


@settings(max_examples=200)
@given(clear_of_limits, st.integers(0, 6), st.booleans(), st.floats(-0.05, 0.999))
def test_near_a_limit_at_rest_the_stop_pushes_the_joint_away_and_no_other(
    q: np.ndarray, i: int, upper: bool, depth: float
) -> None:
    """depth: 0 at the band's edge, 1 at the limit, above 1 past it (into the stand-in's soft limit)."""
    tau = ramped()(_near(q, i, upper, MARGIN * (1.0 - depth)), np.zeros(7))
    others = np.delete(tau, i)
    assert np.array_equal(others, np.zeros(6))
    assert np.all(np.isfinite(tau)) and abs(tau[i]) <= CAP[i] + 1e-12
    push = -tau[i] if upper else tau[i]
    expected = min(CAP[i], DEFAULT.stiffness_nm_rad * MARGIN * min(max(depth, 0.0), 1.0))
    assert push == pytest.approx(expected, rel=1e-9, abs=1e-12)  # away from the limit, the spring's force
    if depth > 0.05:
        assert push > 0


@settings(max_examples=200)
@given(clear_of_limits, st.integers(0, 6), st.booleans(), st.floats(0.0, 1.0), st.floats(-0.02, 0.02))
def test_the_stop_is_continuous_in_the_joint_position(
    q: np.ndarray, i: int, upper: bool, depth: float, step: float
) -> None:
    """No step anywhere, the band's edge included: at rest |tau(q) - tau(q + h)| <= k |h| on the joint."""
    stops = ramped()
    a = stops(_near(q, i, upper, MARGIN * (1.0 - depth)), np.zeros(7))
    b = stops(_near(q, i, upper, MARGIN * (1.0 - depth) + step), np.zeros(7))
    assert abs(a[i] - b[i]) <= DEFAULT.stiffness_nm_rad * abs(step) + 1e-9


@settings(max_examples=200)
@given(clear_of_limits, st.integers(0, 6), st.booleans(), st.floats(0.1, 0.9), st.floats(0.01, 3.0), st.booleans())
def test_in_the_band_the_damper_resists_motion_both_ways(
    q: np.ndarray, i: int, upper: bool, depth: float, speed: float, toward: bool
) -> None:
    """Moving toward the limit the stop pushes harder, moving away less (the joint leaves the band slowly, never
    flung out: at the wrist, with A6 near 0, an undamped stop spun A5 and A7 to twice their rated speed)."""
    stops = ramped()
    qi = _near(q, i, upper, MARGIN * (1.0 - depth))
    dq = np.zeros(7)
    dq[i] = speed if (toward == upper) else -speed  # toward the upper limit is +, toward the lower -
    at_rest, moving = stops(qi, np.zeros(7))[i], stops(qi, dq)[i]
    away = 1.0 if not upper else -1.0  # the push's direction
    if abs(moving) < CAP[i] - 1e-9 and abs(at_rest) < CAP[i] - 1e-9:  # neither saturated
        expected = depth * DEFAULT.damping_nm_s_rad * speed
        assert away * (moving - at_rest) == pytest.approx(expected if toward else -expected, rel=1e-9)
    assert abs(moving) <= CAP[i] + 1e-12


def test_after_a_reset_the_stops_fade_in_over_the_start_ramp() -> None:
    stops = JointStops(Q_LOWER, Q_UPPER, TAU_MAX, DEFAULT, DT)
    q = _near(np.zeros(7), 4, True, 0.0)  # A5 at its upper limit: the full spring, capped
    full = -min(CAP[4], DEFAULT.stiffness_nm_rad * MARGIN)
    ticks = int(DEFAULT.start_ramp_s / DT)
    torques = [stops(q, np.zeros(7))[4] for _ in range(ticks + 5)]
    assert torques[0] == pytest.approx(full / ticks, rel=1e-6)  # one tick's worth of the ramp
    assert all(abs(b) >= abs(a) for a, b in itertools.pairwise(torques))  # monotone
    assert torques[ticks // 2] == pytest.approx(full * (ticks // 2 + 1) / ticks, rel=1e-6)
    assert torques[-1] == pytest.approx(full)
    stops.reset()
    assert stops(q, np.zeros(7))[4] == pytest.approx(full / ticks, rel=1e-6)


def test_a_non_finite_input_or_a_bad_configuration_is_refused() -> None:
    stops = ramped()
    for bad in (math.nan, math.inf):
        q = np.zeros(7)
        q[2] = bad
        with pytest.raises(JointStopError):
            stops(q, np.zeros(7))
        with pytest.raises(ControllerError):  # the control process's safe state
            stops(np.zeros(7), q)
    with pytest.raises(JointStopError, match="shape"):
        stops(np.zeros(6), np.zeros(6))
    with pytest.raises(JointStopError, match="limits"):
        JointStops(Q_UPPER, Q_LOWER, TAU_MAX)
    with pytest.raises(JointStopError, match="rated"):
        JointStops(Q_LOWER, Q_UPPER, -TAU_MAX)
    for field, value in (("margin_deg", 0.0), ("margin_deg", math.nan), ("torque_fraction", 0.6),
                         ("stiffness_nm_rad", -1.0), ("damping_nm_s_rad", math.inf), ("bogus", 1.0)):  # fmt: skip
        with pytest.raises(ValidationError):
            JointStopsConfig.model_validate({field: value})


def _config(tmp_path: Path, **overrides: object) -> SessionConfig:
    """test_control_session's session of the demo patient, as exp1 (AR held at -90 deg) for 20 s."""
    return session_config(tmp_path, **{"scenario": "exp1", "duration_s": 20.0, **overrides})


def test_the_stops_are_on_by_default_and_reach_the_control_law(tmp_path: Path) -> None:
    maps = StrainMapSet.load(DEMO / "strainmaps.npz")
    law = build_controller(_config(tmp_path), maps, RobotModel())
    assert law.joint_stops is not None and law.joint_stops.config == DEFAULT
    custom = JointStopsConfig(margin_deg=4.0, stiffness_nm_rad=300.0)
    law = build_controller(_config(tmp_path, joint_stops=custom.model_dump()), maps, RobotModel())
    assert law.joint_stops is not None and law.joint_stops.config == custom
    assert build_controller(_config(tmp_path, joint_stops={"enabled": False}), maps, RobotModel()).joint_stops is None


def _closest_to_a_limit_deg(tmp_path: Path, joint_stops: dict[str, object]) -> tuple[np.ndarray, bool, str]:
    tmp_path.mkdir()
    cfg = _config(tmp_path, joint_stops=joint_stops)
    outcome = run_session(cfg)
    q = read_log(cfg.log_path).field("/joint_state", "q")
    return np.degrees(np.minimum(q - Q_LOWER, Q_UPPER - q).min(axis=0)), outcome.safe_state, outcome.reason


def test_in_closed_loop_exp1_keeps_every_joint_off_its_limits_with_the_stops(tmp_path: Path) -> None:
    """exp1 (AR held at -90 deg) on the demo placement, 20 s on the stand-in: without the stops A7 goes past its
    limit (into MuJoCo's soft limit; a real iiwa would stop there); with them no joint comes within 1 deg of a
    limit (its start, A5 1.7 deg from its limit, included) and the session runs its duration."""
    without, safe, reason = _closest_to_a_limit_deg(tmp_path / "off", {"enabled": False})
    assert not safe, reason
    assert without.min() < 0.0, without  # past a limit: the premise of this test
    with_stops, safe, reason = _closest_to_a_limit_deg(tmp_path / "on", {"enabled": True})
    assert not safe, reason
    assert with_stops.min() > 1.0, with_stops


def test_the_hold_keeps_the_end_stops(tmp_path: Path) -> None:
    """The hold (pause, the safe state, a session's end) commands the stops too: at rest at its captured pose with
    A5 2 deg from its limit, its command is the arm's weight plus the stop's push (a pause can last minutes with
    the patient pushing toward the limit)."""
    law = build_controller(_config(tmp_path), StrainMapSet.load(DEMO / "strainmaps.npz"), RobotModel())
    assert law.joint_stops is not None
    q = _near(np.radians([10.0, 30.0, 0.0, -60.0, 0.0, 45.0, 0.0]), 4, True, math.radians(2.0))
    zero = np.zeros(7)
    stop = zero
    for _ in range(int(DEFAULT.start_ramp_s / DT) + 1):
        stop = law.joint_stops(q, zero)  # the session's ramp, done
    assert stop[4] < -1.0 and np.count_nonzero(stop) == 1  # A5 pushed away from its upper limit
    hold = Hold(law)
    hold.capture(q)
    for _ in range(500):  # past the guard's rate limit (1 Nm a tick) from a zero command
        tau = hold.tick(q, zero)
    R, p = law.robot.arm_pose(q)
    assert law.arm_gravity is not None
    F_g, M_g = law.arm_gravity(R, p)
    weight = law.robot.arm_jacobian(q).T @ np.concatenate((F_g, M_g))
    np.testing.assert_allclose(tau, weight + stop, atol=1e-9)
