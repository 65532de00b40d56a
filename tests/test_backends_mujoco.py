"""MujocoBackend: the coupled robot + patient stays finite, the brace follows the elbow, it is
deterministic, and bad inputs are refused with clear errors."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest

from controller.arm import arm_gravity_wrench
from controller.backends import Backend, MujocoBackend
from controller.backends.scenarios import get_scenario
from controller.errors import BackendError, RobotError
from controller.rotations import log_so3

DEMO = json.loads((Path(__file__).resolve().parents[1] / "profiles" / "demo" / "patient.json").read_text())


def make(scenario: str = "exp3", rate_hz: float = 500.0, seed: int = 0) -> MujocoBackend:
    return MujocoBackend.from_profile(DEMO, scenario, rate_hz, seed=seed)


@pytest.mark.parametrize("scenario", ["exp1", "exp2", "exp3", "explore", "passive"])
def test_starts_at_the_scenario_pose_with_the_brace_on_the_elbow(scenario: str) -> None:
    b = make(scenario)
    assert isinstance(b, Backend)
    truth = b.truth()
    np.testing.assert_allclose(truth["alpha_deg"], get_scenario(scenario).start_deg, atol=1e-9)
    R_arm, p_arm = b.robot.arm_pose(b.read_state().q)
    R_ee, p_ee = b.shoulder.ee_pose(truth["alpha_deg"])  # thesis B.1 on the simulated arm's angles
    np.testing.assert_allclose(p_arm, p_ee, atol=1e-6)
    assert np.linalg.norm(log_so3(R_ee.T @ R_arm)) < 1e-5


def test_zero_command_stays_finite_and_the_arm_frame_tracks_the_elbow() -> None:
    b = make("exp3")
    worst_m = worst_rad = 0.0
    for _ in range(500):  # 1 s at 500 Hz, the arm's weight pulling the robot down
        b.send_command(np.zeros(7))
        b.step()
        state, truth = b.read_state(), b.truth()
        assert np.isfinite(state.q).all() and np.isfinite(state.dq).all()
        R_arm, p_arm = b.robot.arm_pose(state.q)
        R_ee, p_ee = b.shoulder.ee_pose(truth["alpha_deg"])
        worst_m = max(worst_m, float(np.linalg.norm(p_arm - p_ee)))
        worst_rad = max(worst_rad, float(np.linalg.norm(log_so3(R_ee.T @ R_arm))))
    assert state.t == pytest.approx(1.0)
    assert worst_m < 1e-3 and worst_rad < 0.01  # the coupling holds within 1 mm and 0.6 deg
    assert np.abs(state.tau_measured).max() > 1.0  # gravity compensation shows in the measured torques


def test_with_the_arm_gravity_compensated_the_patient_follows_the_target() -> None:
    b = make("exp2")
    seg = b._segments
    for _ in range(2500):  # 5 s: AR target 22 -> 36
        q = b.read_state().q
        F, M = arm_gravity_wrench(*b.robot.arm_pose(q), seg)
        b.send_command(b.robot.arm_jacobian(q).T @ np.concatenate((F, M)))
        b.step()
    truth = b.truth()
    np.testing.assert_allclose(truth["alpha_deg"], truth["target_deg"], atol=3.0)
    assert truth["alpha_deg"][0] > 30.0
    assert np.linalg.norm(truth["tau_patient_Nm"]) <= 15.0


def test_the_coupling_force_carries_the_arms_weight() -> None:
    b = make("passive")
    for _ in range(100):  # 0.2 s: the weld starts unloaded, the arm settles into the brace
        q = b.read_state().q
        F, M = arm_gravity_wrench(*b.robot.arm_pose(q), b._segments)
        b.send_command(b.robot.arm_jacobian(q).T @ np.concatenate((F, M)))
        b.step()
    # the brace holds the arm up: the force on the arm is the arm's weight, reversed
    np.testing.assert_allclose(b.truth()["coupling_force_N"], F, atol=0.02 * np.linalg.norm(F))


def test_deterministic_for_a_seed() -> None:
    runs = []
    for seed in (3, 3, 4):
        b = make("explore", seed=seed)
        for _ in range(200):
            b.step()
        runs.append(b.read_state())
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].dq, runs[1].dq)
    assert not np.array_equal(runs[0].q, runs[2].q)


@pytest.mark.parametrize(
    ("tau", "match"),
    [
        ([0, 0, math.nan, 0, 0, 0, 0], "finite"),
        (np.zeros(6), "7 finite numbers"),
        ([0, 0, 0, 0, 0, 0, 41.0], r"tau_cmd\[6\] = 41 Nm beyond the limit of A7: \+-40 Nm"),
    ],
)
def test_bad_commands_are_refused_and_the_last_one_stays(tau: object, match: str) -> None:
    b = make("passive")
    b.send_command(np.full(7, 1.0))
    with pytest.raises(BackendError, match=match):
        b.send_command(tau)
    assert np.array_equal(b._tau_cmd, np.full(7, 1.0))


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(BackendError, match=r"valid scenarios: flexion, .*exp1, exp2, exp3, explore, passive"):
        make("walk")
    with pytest.raises(BackendError, match="rate_hz"):
        make(rate_hz=10.0)
    with pytest.raises(BackendError, match="lacks the field 'body_mass_kg'"):
        MujocoBackend.from_profile({k: v for k, v in DEMO.items() if k != "body_mass_kg"}, "exp1", 500.0)
    with pytest.raises(RobotError, match="unreachable"):  # shoulder 3 m away
        MujocoBackend(np.eye(3), [0.0, 3.0, 0.8], 0.3, 75.0, "exp1", 500.0)


def test_closed_backend_refuses_steps() -> None:
    b = make("passive")
    b.close()
    b.close()
    with pytest.raises(BackendError, match="closed"):
        b.step()


def test_substeps_keep_the_physics_step_at_most_1_ms() -> None:
    assert make(rate_hz=200.0).substeps == 5
    assert make(rate_hz=500.0).substeps == 2
    assert make(rate_hz=1000.0).substeps == 1


def test_the_sim_compensates_the_robots_gravity_like_the_model() -> None:
    b = make("exp3")
    state = b.read_state()  # before any step: zero command, the motors carry gravity compensation only
    np.testing.assert_allclose(state.tau_measured, b.robot.gravity(state.q), atol=1e-9)


@pytest.mark.exclusive_cpu  # a bound on time.perf_counter()
def test_realtime_sleeps_to_the_wall_clock() -> None:
    b = MujocoBackend.from_profile(DEMO, "passive", 500.0, realtime=True)
    t0 = time.perf_counter()
    for _ in range(25):
        b.step()
    assert time.perf_counter() - t0 >= 25 * 0.002 - 1e-3
