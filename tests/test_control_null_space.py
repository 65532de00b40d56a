"""The null-space law (controller.control.null_space): its torque does no work in task space, its friction term
cancels exactly the friction's reaction to the self-motion (and the passive arm stays put with it, not without),
its posture converges in simulation while the task-space wrench stays the arm's weight, its limit spring pushes a
joint away from its limit, its singularity term raises the manipulability, and every result is finite and bounded."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

import controller.backends.mujoco_backend as mujoco_backend
from controller.backends.scenarios import get_scenario
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.null_space import (
    ALIGNING_JOINTS,
    START_DELAY_S,
    NullSpaceConfig,
    NullSpaceController,
    NullSpaceError,
    alignment_torque,
    dynamically_consistent_projection,
    friction_reaction_torque,
    joint_limit_torque,
    log_manipulability_gradient,
)
from controller.control.session import build_controller, make_backend
from controller.errors import ControllerError
from controller.maps import StrainMapSet
from controller.robot.description import JOINT_DAMPING, JOINT_FRICTION, Q_LOWER, Q_UPPER
from controller.robot.model import RobotModel

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"
PROFILE = json.loads((DEMO / "patient.json").read_text())
ROBOT = RobotModel()
DEFAULT = NullSpaceConfig()

unit = st.floats(0.002, 0.998)  # strictly within the limits
joint_positions = st.tuples(*[unit] * 7).map(lambda u: Q_LOWER + np.array(u) * (Q_UPPER - Q_LOWER))
joint_speeds = st.tuples(*[st.floats(-1.5, 1.5)] * 7).map(np.array)  # rad/s, about the rated speeds


def task_acceleration(q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(6,) the arm frame's acceleration [m/s^2; rad/s^2] that tau (7,) Nm gives from rest: J M^-1 tau."""
    return ROBOT.arm_jacobian(q) @ ROBOT.mass_inverse(q) @ tau


def task_wrench(q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(6,) [N; Nm] the wrench at the arm frame that tau (7,) Nm amounts to, dynamically consistent:
    Lambda J M^-1 tau, Lambda = (J M^-1 J^T)^-1 (so J^T F gives back F)."""
    J, Minv = ROBOT.arm_jacobian(q), ROBOT.mass_inverse(q)
    return np.linalg.solve(J @ Minv @ J.T, J @ Minv @ tau)


def mobility(q: np.ndarray) -> float:
    """The smallest eigenvalue of J M^-1 J^T at q (where the projector's damping starts, DEFAULT.mobility_min)."""
    J = ROBOT.arm_jacobian(q)
    return float(np.linalg.eigvalsh(J @ ROBOT.mass_inverse(q) @ J.T)[0])


# ---------------------------------------------------------------------------------------------------------------
# No work in task space


@settings(max_examples=200)
@given(joint_positions, joint_speeds, joint_positions)
def test_the_null_space_torque_does_no_work_in_task_space(q: np.ndarray, dq: np.ndarray, posture: np.ndarray) -> None:
    """J M^-1 tau_ns = 0 (to rounding) wherever the projector is undamped, and so its task-space power
    F_ns . (J dq) at any speed; finite and capped everywhere."""
    ns = NullSpaceController(ROBOT, NullSpaceConfig(start_ramp_s=0.0, posture_deg=tuple(np.degrees(posture))))
    tau = ns(q, dq, ROBOT.arm_jacobian(q)).tau
    assert np.isfinite(tau).all() and np.abs(tau).max() <= DEFAULT.torque_max_nm * (1 + 1e-12)
    if mobility(q) >= DEFAULT.mobility_min:
        scale = np.abs(ROBOT.arm_jacobian(q)).max() * np.abs(ROBOT.mass_inverse(q)).max() * max(1.0, np.abs(tau).max())
        assert np.abs(task_acceleration(q, tau)).max() <= 1e-10 * scale
        assert np.abs(task_wrench(q, tau)).max() <= 1e-8 * max(1.0, np.abs(tau).max())
        power_w = task_wrench(q, tau) @ (ROBOT.arm_jacobian(q) @ dq)  # W: what the patient's arm would receive
        assert abs(power_w) <= 1e-8 * max(1.0, np.abs(tau).max()) * np.abs(ROBOT.arm_jacobian(q) @ dq).sum()


def joint_friction(dq: np.ndarray, c: NullSpaceConfig = DEFAULT) -> np.ndarray:
    """(7,) Nm: the friction model's torque against a joint motion dq (it acts as -joint_friction(dq))."""
    return c.friction_viscous_nm_s_rad * dq + c.friction_coulomb_nm * np.tanh(dq / c.friction_speed_rad_s)


@settings(max_examples=200)
@given(joint_positions, joint_speeds, st.floats(-1.0, 1.0))
def test_the_friction_term_cancels_the_task_acceleration_of_the_self_motions_friction(
    q: np.ndarray, dq: np.ndarray, elbow: float
) -> None:
    """tau_friction - tau_f(dq_n) gives the arm frame no acceleration (the self-motion's friction, compensated, no
    longer pushes the patient), dq_n is a self-motion (J dq_n = 0), a pure task motion (dq = J-bar xdot, no
    self-motion) gets none, and the default model is the stand-in's friction."""
    assert (DEFAULT.friction_viscous_nm_s_rad, DEFAULT.friction_coulomb_nm) == (JOINT_DAMPING, JOINT_FRICTION)
    J, Minv = ROBOT.arm_jacobian(q), ROBOT.mass_inverse(q)
    if mobility(q) < DEFAULT.mobility_min:
        return  # damped there (bounded: the cap, tested through the controller below)
    n = np.linalg.svd(J)[2][-1]  # the self-motion direction (unit)
    dq = dq + elbow * n
    tau, dq_n = friction_reaction_torque(dq, J, Minv, DEFAULT)
    assert np.abs(J @ dq_n).max() <= 1e-9 * (1 + np.abs(dq).max())
    residual = task_acceleration(q, tau - joint_friction(dq_n))
    scale = np.abs(J).max() * np.abs(Minv).max() * (1 + np.abs(tau).max())
    assert np.abs(residual).max() <= 1e-9 * scale
    Lam = np.linalg.inv(J @ Minv @ J.T)
    task_only = Minv @ J.T @ Lam @ (J @ dq)  # the dynamically consistent task part of dq
    assert np.abs(friction_reaction_torque(task_only, J, Minv, DEFAULT)[0]).max() <= 1e-9 * (1 + np.abs(dq).max())
    none = NullSpaceConfig(friction_viscous_nm_s_rad=0.0, friction_coulomb_nm=0.0)
    assert not friction_reaction_torque(dq, J, Minv, none)[0].any()
    r = NullSpaceController(ROBOT, NullSpaceConfig(friction_viscous_nm_s_rad=20.0))(q, 10 * dq, J)  # capped
    assert np.abs(r.tau_friction).max() <= DEFAULT.friction_torque_max_nm * (1 + 1e-12)


@settings(max_examples=100)
@given(joint_positions, st.tuples(*[st.floats(-20, 20)] * 7).map(np.array))
def test_the_projection_is_idempotent_and_keeps_the_task_torques_out(q: np.ndarray, tau0: np.ndarray) -> None:
    """N^T N^T = N^T, and a task torque J^T F projects to zero: the projector removes exactly the task part."""
    J, Minv = ROBOT.arm_jacobian(q), ROBOT.mass_inverse(q)
    if mobility(q) < DEFAULT.mobility_min:
        return  # damped there: neither holds exactly (bounded instead, see the singular test)

    def proj(t: np.ndarray) -> np.ndarray:
        return dynamically_consistent_projection(t, J, Minv, DEFAULT.mobility_min, DEFAULT.damping_max)

    once = proj(tau0)
    assert np.allclose(proj(once), once, atol=1e-9 * (1 + np.abs(tau0).max()))
    task = J.T @ np.array([5.0, -3.0, 2.0, 0.5, 0.2, -0.4])
    assert np.abs(proj(task)).max() <= 1e-9 * np.abs(task).max()


def test_the_static_projector_would_push_the_patient() -> None:
    """Why the dynamically consistent projector: the static one, I - J^T (J^+)^T, removes the force at rest but
    still accelerates the arm frame (what the patient in the brace would feel); the one used does not."""
    q = np.radians([10.0, 40.0, -20.0, -80.0, 30.0, 50.0, 10.0])
    J = ROBOT.arm_jacobian(q)
    tau0 = np.array([3.0, -2.0, 4.0, 1.0, -2.0, 1.0, 0.5])
    static = tau0 - J.T @ np.linalg.pinv(J).T @ tau0
    dynamic = dynamically_consistent_projection(tau0, J, ROBOT.mass_inverse(q), 0.005, 0.005)
    assert np.abs(np.linalg.pinv(J).T @ static).max() < 1e-9  # no static force
    assert np.linalg.norm(task_acceleration(q, static)) > 0.1  # but it accelerates the arm frame
    assert np.linalg.norm(task_acceleration(q, dynamic)) < 1e-9


def test_at_a_task_singularity_the_torque_stays_finite_and_capped() -> None:
    """The arm straight (joint 4 at 0, joints 1 and 3, 5 and 7 aligned): the damped inverse keeps it bounded."""
    ns = NullSpaceController(ROBOT, NullSpaceConfig(start_ramp_s=0.0, posture_deg=(30, 20, -30, 40, 20, 30, 10)))
    for q in (np.zeros(7), np.radians([0, 1e-6, 0, 1e-6, 0, 1e-6, 0]), np.radians([20, 0, 0, 0, 0, 0, 5])):
        assert mobility(q) < DEFAULT.mobility_min
        r = ns(q, np.full(7, 0.3), ROBOT.arm_jacobian(q))
        assert np.isfinite(r.tau).all() and np.abs(r.tau).max() <= DEFAULT.torque_max_nm * (1 + 1e-12)
        assert r.manipulability < 1e-6


# ---------------------------------------------------------------------------------------------------------------
# The terms: limits, singularities, the exact gradient


@settings(max_examples=100)
@given(joint_positions, st.integers(0, 6), st.booleans(), st.floats(0.02, 0.99))
def test_near_a_limit_the_null_space_pushes_the_joint_away(q: np.ndarray, i: int, upper: bool, depth: float) -> None:
    """A joint within the margin of its limit, the arm at rest at its posture: the null-space torque never
    accelerates it toward the limit, and does away from it wherever the self-motion moves that joint."""
    margin = math.radians(DEFAULT.limit_margin_deg)
    q = q.clip(Q_LOWER + margin, Q_UPPER - margin)  # the other joints outside their bands
    q[i] = Q_UPPER[i] - depth * margin if upper else Q_LOWER[i] + depth * margin
    only_limits = NullSpaceConfig(
        start_ramp_s=0.0, posture_deg=tuple(np.degrees(q)), manipulability_gain_nm=0.0, alignment_stiffness_nm_rad=0.0
    )
    ns = NullSpaceController(ROBOT, only_limits)
    J = ROBOT.arm_jacobian(q)
    r = ns(q, np.zeros(7), J)
    ddq = ROBOT.mass_inverse(q) @ r.tau  # from rest: the joint accelerations the torque gives
    away = -1.0 if upper else 1.0
    assert ddq[i] * away >= -1e-9 * max(1.0, np.abs(ddq).max())  # (rounding where the joint cannot move)
    n = np.linalg.svd(J)[2][-1]  # the self-motion direction (unit)
    if abs(n[i]) > 0.1 and mobility(q) >= DEFAULT.mobility_min and depth < 0.9:
        assert ddq[i] * away > 0.0
    assert r.limit_distance_rad == pytest.approx(min((q - Q_LOWER).min(), (Q_UPPER - q).min()))


@settings(max_examples=100)
@given(joint_positions, st.sampled_from(ALIGNING_JOINTS), st.floats(-0.4, 0.4))
def test_near_an_alignment_the_null_space_pushes_the_joint_away_from_zero(q: np.ndarray, i: int, x: float) -> None:
    """Joint 2 or 6 within the alignment margin of 0 (joints 1 and 3, or 5 and 7, nearly on one axis), at rest
    at its posture: the null-space torque never accelerates it toward 0."""
    margin = math.radians(DEFAULT.limit_margin_deg)
    q = q.clip(Q_LOWER + margin, Q_UPPER - margin)
    for j in ALIGNING_JOINTS:  # the other aligning joint outside its band
        q[j] = q[j] if abs(q[j]) > math.radians(DEFAULT.alignment_margin_deg) else math.radians(40.0)
    q[i] = x
    ns = NullSpaceController(
        ROBOT, NullSpaceConfig(start_ramp_s=0.0, posture_deg=tuple(np.degrees(q)), manipulability_gain_nm=0.0)
    )
    ddq = ROBOT.mass_inverse(q) @ ns(q, np.zeros(7), ROBOT.arm_jacobian(q)).tau
    assert ddq[i] * math.copysign(1.0, x) >= -1e-9 * max(1.0, np.abs(ddq).max())
    tau = alignment_torque(q, math.radians(DEFAULT.alignment_margin_deg), DEFAULT.alignment_stiffness_nm_rad)
    assert (tau[i] == 0.0) == (abs(x) >= math.radians(DEFAULT.alignment_margin_deg) or x == 0.0)
    assert np.count_nonzero(tau) <= 1


def test_the_limit_spring_is_zero_outside_the_margin_and_grows_towards_the_limit() -> None:
    margin, k = math.radians(15.0), 40.0
    lo, hi = Q_LOWER[0], Q_UPPER[0]
    tau = [joint_limit_torque(np.array([x]), np.array([lo]), np.array([hi]), margin, k)[0]
           for x in (0.0, hi - margin - 1e-9, hi - margin / 2, hi, lo + margin / 2)]  # fmt: skip
    assert tau[0] == 0.0 and tau[1] == 0.0
    assert tau[2] == pytest.approx(-k * margin / 2) and tau[3] == pytest.approx(-k * margin)
    assert tau[4] == pytest.approx(k * margin / 2)


@settings(max_examples=100)
@given(joint_positions)
def test_the_log_manipulability_gradient_matches_finite_differences(q: np.ndarray) -> None:
    w, grad = log_manipulability_gradient(ROBOT.arm_jacobian(q))
    assert w == pytest.approx(math.sqrt(np.linalg.det(ROBOT.arm_jacobian(q) @ ROBOT.arm_jacobian(q).T)))
    if w < 1e-3:
        return  # near a singularity ln w is too steep for central differences of this step
    h = 1e-6
    fd = np.array([
        (math.log(log_manipulability_gradient(ROBOT.arm_jacobian(q + h * e))[0])
         - math.log(log_manipulability_gradient(ROBOT.arm_jacobian(q - h * e))[0])) / (2 * h)
        for e in np.eye(7)
    ])  # fmt: skip
    assert np.allclose(grad, fd, rtol=1e-4, atol=1e-5 * max(1.0, np.abs(grad).max()))


@settings(max_examples=100)
@given(joint_positions)
def test_near_a_singularity_the_null_space_raises_the_manipulability(q: np.ndarray) -> None:
    """Below manipulability_min, at rest at its posture, the torque's joint accelerations raise w (d ln w/dt's
    rate, grad_ln_w . ddq, is >= 0): it steers the self-motion away from the singular configuration."""
    q = q.clip(Q_LOWER + 0.3, Q_UPPER - 0.3)  # out of the limit bands
    J = ROBOT.arm_jacobian(q)
    _, grad = log_manipulability_gradient(J)
    ns = NullSpaceController(
        ROBOT,
        NullSpaceConfig(
            start_ramp_s=0.0, posture_deg=tuple(np.degrees(q)), manipulability_min=0.5, alignment_stiffness_nm_rad=0.0
        ),
    )
    ddq = ROBOT.mass_inverse(q) @ ns(q, np.zeros(7), J).tau
    assert grad @ ddq >= -1e-9 * max(1.0, np.abs(grad).max())


def test_after_a_reset_the_torque_waits_then_ramps_in() -> None:
    """Zero for START_DELAY_S (while the guard ramps the arm's weight in), then linear over start_ramp_s, so the
    guard's per-joint rate limit never clips it (which would turn it into a push on the arm)."""
    q = np.radians([10.0, 40.0, -20.0, -80.0, 30.0, 50.0, 10.0])
    posture = tuple(np.degrees(q) + 5.0)
    ns = NullSpaceController(ROBOT, NullSpaceConfig(posture_deg=posture, start_ramp_s=1.0), dt=0.002)
    J = ROBOT.arm_jacobian(q)
    peaks = np.array([np.abs(ns(q, np.zeros(7), J).tau).max() for _ in range(700)])  # 1.4 s
    full = np.abs(
        NullSpaceController(ROBOT, NullSpaceConfig(posture_deg=posture, start_ramp_s=0.0))(q, np.zeros(7), J).tau
    ).max()
    assert full > 0.1 and (peaks[: int(START_DELAY_S / 0.002)] == 0.0).all()
    assert peaks[350] == pytest.approx(full * (0.7 - START_DELAY_S) / 1.0, rel=0.02)  # at 0.7 s: half way
    assert np.allclose(peaks[650:], full) and np.diff(peaks).max() <= full * 0.002 / 1.0 + 1e-12
    ns.reset()
    assert np.abs(ns(q, np.zeros(7), J).tau).max() == 0.0  # and again after a reset


def test_a_non_finite_input_raises_a_controller_error() -> None:
    ns = NullSpaceController(ROBOT)
    q = np.radians([10.0, 40.0, -20.0, -80.0, 30.0, 50.0, 10.0])
    with pytest.raises(NullSpaceError) as caught:
        ns(q, np.array([0.0, np.nan, 0, 0, 0, 0, 0]), ROBOT.arm_jacobian(q))
    assert isinstance(caught.value, ControllerError)  # the control process turns it into its safe state
    with pytest.raises(NullSpaceError):
        ns(q, np.zeros(6), ROBOT.arm_jacobian(q))


def test_the_config_refuses_a_posture_outside_the_limits_and_non_finite_gains() -> None:
    with pytest.raises(ValidationError, match="joint A4"):
        NullSpaceConfig(start_ramp_s=0.0, posture_deg=(0, 0, 0, 125, 0, 0, 0))
    with pytest.raises(ValidationError):
        NullSpaceConfig(start_ramp_s=0.0, posture_deg=(0, 0, 0, math.nan, 0, 0, 0))
    with pytest.raises(ValidationError):
        NullSpaceConfig(stiffness_nm_rad=math.inf)
    with pytest.raises(ValidationError):
        NullSpaceConfig(torque_max_nm=0.0)


# ---------------------------------------------------------------------------------------------------------------
# In the session: the parameters reach the law; the posture converges in simulation, the wrench unchanged


def _config(tmp_path: Path, **overrides: object) -> SessionConfig:
    fields: dict[str, object] = {
        "patient": PatientPlacement.from_profile(PROFILE, name="demo"),
        "maps_path": DEMO / "strainmaps.npz",
        "scenario": "passive",  # the arm's weight only, at a safe pose
        "duration_s": 5.0,
        "realtime": False,
        "log_path": tmp_path / "session.mcap",
        "hold_s": 0.2,
    }
    fields.update(overrides)
    return SessionConfig.model_validate(fields)


def test_the_null_space_parameters_reach_the_control_law(tmp_path: Path) -> None:
    maps = StrainMapSet.load(DEMO / "strainmaps.npz")
    posture = (10.0, 30.0, 0.0, -60.0, 0.0, 45.0, 0.0)
    ns = NullSpaceConfig(enabled=True, posture_deg=posture, stiffness_nm_rad=7.0, damping_nm_s_rad=3.0,
                         limit_margin_deg=12.0, torque_max_nm=6.0)  # fmt: skip
    law = build_controller(_config(tmp_path, null_space=ns.model_dump()), maps, ROBOT)
    assert law.null_space is not None and law.null_space.config == ns
    assert np.allclose(np.asarray(law.null_space.posture), np.radians(posture))
    assert build_controller(_config(tmp_path, null_space={"enabled": False}), maps, ROBOT).null_space is None
    assert _config(tmp_path).null_space == NullSpaceConfig() and NullSpaceConfig().enabled  # on by default
    assert build_controller(_config(tmp_path), maps, ROBOT).null_space is not None


def test_the_posture_converges_in_simulation_and_the_task_wrench_stays_the_arms_weight(tmp_path: Path) -> None:
    """The passive patient's arm in the brace (MuJoCo stand-in), the posture set 20 deg along the self-motion from
    the start: the null-space error n^T (q_p - q) falls below 5 % within 3 s; on every tick after the guard's
    start ramp the command's task-space wrench, but for the friction term's, is the arm's weight (to rounding);
    and the brace's force on the arm, which the simulator measures, stays within 1 N of that weight (36 N) while
    the elbow turns."""
    cfg = _config(tmp_path)
    backend = make_backend(cfg)
    q0 = np.array(backend.q0)  # type: ignore[attr-defined]
    backend.close()
    n = np.linalg.svd(ROBOT.arm_jacobian(q0))[2][-1]
    posture = q0 + math.radians(20.0) * n / np.abs(n).max()
    assert mobility(q0) >= DEFAULT.mobility_min
    # stiffer and less damped than the defaults (3 Nm/rad, 15 Nm s/rad: an overdamped 5 s), to converge in 3 s;
    # no alignment spring (this start has q6 within its band, which would move the equilibrium off the posture)
    gains = {
        "enabled": True,
        "stiffness_nm_rad": 10.0,
        "damping_nm_s_rad": 5.0,
        "torque_max_nm": 10.0,
        "alignment_stiffness_nm_rad": 0,
    }
    # no soft end stops either (controller.control.joint_stops: a task-space torque, on purpose): this start has
    # A2 5.4 deg from its limit, inside their band, and they would push the arm while the elbow turns
    cfg = _config(
        tmp_path, null_space={"posture_deg": tuple(np.degrees(posture)), **gains}, joint_stops={"enabled": False}
    )
    backend = make_backend(cfg)
    law = build_controller(cfg, StrainMapSet.load(DEMO / "strainmaps.npz"), ROBOT)

    def error(x: np.ndarray) -> float:  # the posture error along the self-motion at x (rad)
        n_x = np.linalg.svd(ROBOT.arm_jacobian(x))[2][-1]
        return abs(float(n_x @ (posture - x)))

    e0, errors, moved = error(q0), [], 0.0
    assert e0 > math.radians(19.0)
    for k in range(2000):  # 4 s at 500 Hz
        state = backend.read_state()
        r = law.tick(state.q, state.dq)
        backend.send_command(r.tau_cmd)
        backend.step()
        assert k < 50 or not (r.safety.unsafe or r.saturated or r.rate_limited)
        if k >= 150 and k % 10 == 0:  # after the start (the guard ramps the weight in over 0.1 s), every 20 ms
            weight = np.concatenate((r.F_g, r.M_g))  # and the friction term's wrench, which removes a force
            assert np.allclose(task_wrench(state.q, r.tau_cmd - r.tau_friction), weight, atol=1e-9)
            coupling = backend.truth()["coupling_force_N"]  # type: ignore[attr-defined]
            assert np.linalg.norm(coupling - r.F_g) < 1.0, (k, coupling, r.F_g)
            errors.append((k, error(state.q)))
            moved = max(moved, float(np.abs(state.q - q0).max()))
    assert max(e for k, e in errors if k >= 1500) < 0.05 * e0
    assert moved > math.radians(10.0)  # the joints did move: the self-motion, not a frozen arm


def _passive_drift_m(tmp_path: Path, null_space: dict[str, object]) -> float:
    """The largest drift (m) of the arm frame over 0.5..1.5 s, the passive, weightless patient arm in the brace
    (the robot carries its weight, nothing else holds it but the joints' friction) from the start pose of
    tests/test_safety_behaviour.py's passive hold, [-60, 95, 60] deg: joint 5 at 158 deg (12 deg from its
    limit) and joint 2 at 9.5 deg, so the limit and alignment springs turn the elbow from the start."""
    scenario = get_scenario("passive")._replace(start_deg=np.array([-60.0, 95.0, 60.0]))
    cfg = _config(tmp_path, null_space=null_space, threshold=2.4)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mujoco_backend, "get_scenario", lambda name, seed=0: scenario)
        backend = make_backend(cfg)
    law = build_controller(cfg, StrainMapSet.load(DEMO / "strainmaps.npz"), ROBOT)
    positions, moved = [], 0.0
    for k in range(750):
        state = backend.read_state()
        r = law.tick(state.q, state.dq)
        backend.send_command(r.tau_cmd)
        backend.step()
        if k >= 250:
            positions.append(ROBOT.arm_pose(state.q)[1])
            moved = max(moved, float(np.abs(state.q - backend.q0).max()))  # type: ignore[attr-defined]
    assert moved > math.radians(2.0)  # the elbow did turn
    p = np.array(positions)
    return float(np.linalg.norm(p - p[0], axis=1).max())


def test_with_the_friction_term_the_self_motion_leaves_the_passive_arm_where_it_is(tmp_path: Path) -> None:
    """The bound is tests/test_safety_behaviour.py's for the same start (a tenth of the uncompensated sag,
    2.5 mm): with the law on it holds (measured 0.07 mm), without the friction term it does not (12 mm: the
    friction's reaction to the turning elbow pushes an arm nothing else holds); the law off: 1.0 mm."""
    on = _passive_drift_m(tmp_path / "on", {"enabled": True})
    no_friction = {"enabled": True, "friction_viscous_nm_s_rad": 0.0, "friction_coulomb_nm": 0.0}
    assert on < 0.0025 < _passive_drift_m(tmp_path / "nf", no_friction), on
