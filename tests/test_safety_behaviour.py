"""The safety behaviour the docs claim (docs/control.md, docs/safety-core.md), asserted as behaviour, at bounds
derived from physics or measurement, so that a change that would hurt a patient fails a test (issue 16;
scripts/mutants.py applies such changes and checks that these tests catch each).

The closed-loop sessions run on the demo patient and its maps (no reference data), with a simulated patient of
this file's own (`pushing`): it starts at a safe pose at AR -60 and pushes its target 23 degrees of PE into the
large zone of the demo maps at PE > 102 (AR -90..-22, about SE 40..100 at threshold 2.4), holds, and returns. So
these tests do not depend on the built-in scenarios (controller/backends/scenarios.py), only on the demo maps
having that zone (checked first, with the numbers, by test_the_demo_maps_have_the_zone_the_push_enters).

Bounds used below (demo patient: upper arm 0.30 m, the arm frame at the elbow, d = 0.30 m from the shoulder):
- Stiffness about the shoulder. A change of PE by theta at elevation SE turns the arm frame by theta and moves it
  by d sin(SE) theta, so the Cartesian stiffness (k_pos, k_rot) resists it with k_eff = k_pos (d sin SE)^2 + k_rot
  (the high profile at SE 60: 800 * 0.26^2 + 30 = 84 Nm/rad). A patient torque tau deflects a hold by
  tau / k_eff statically, times 1 + exp(-pi xi / sqrt(1 - xi^2)) = 1.046 for the overshoot of a mode damped at
  xi = 0.7: a drift of d sin(SE) * 1.046 * tau_max / k_eff, with tau_max the largest patient torque logged
  (15.9 mm for the 4.9 Nm of the hold test). The hold starts with the arm moving (the patient pushes at up to
  20 deg/s), whose momentum the spring also absorbs: measured 14.5 mm, so the bound allows 25 % on the static one.
- A hold that carries the arm's weight leaves no static load: the passive arm's hold drift is transient only. The
  bound is a tenth of the sag an uncompensated arm would have in the hold (its weight's moment about the
  shoulder over k_pos d^2 + k_rot, times d; about 18 mm): a missing or wrong compensation moves it by the whole sag.
- Torque steps per tick: the guard's rate limit dtau_max dt (500 Nm/s * 2 ms = 1 Nm per joint).
- Penetration into a zone (rotation from the actual pose to the field's safe pose): dynamic, the patient enters at
  about 20 deg/s. Measured 3.0 deg with the test's K_high (1200 N/m, 45 Nm/rad; k_eff 123 Nm/rad); the bound is
  4.5 deg (1.5 times). The low profile (k_eff 29 Nm/rad) lets the same push in about four times as far.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import controller.backends.mujoco_backend as mujoco_backend
from controller.arm import arm_gravity_wrench, arm_segments
from controller.backends.scenarios import Scenario, get_scenario
from controller.control import telemetry
from controller.control.channel import new_key
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.law import SafetyController
from controller.control.log_precision import DECIMALS
from controller.control.log_reader import read_log
from controller.control.null_space import NullSpaceConfig, friction_reaction_torque
from controller.control.session import build_controller, make_backend, run_session
from controller.control.telemetry import TelemetryPublisher
from controller.errors import KinematicsError
from controller.impedance import DAMPING_RATIO
from controller.maps import StrainMapSet
from controller.robot.model import RobotModel
from controller.rotations import log_so3
from controller.safety import SafetyField
from controller.safety.map_safe_set import MapSafeSet
from controller.shoulder import ShoulderFrame
from controller.zones import Ellipse, ZoneSet, compute_zones

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"
PROFILE = json.loads((DEMO / "patient.json").read_text())
ROBOT = RobotModel()

START_DEG = (-60.0, 95.0, 60.0)  # safe on the demo maps at 2.4 (the zone's edge is at PE 102.4 at SE 60)
PUSH_DEG = (-60.0, 118.0, 60.0)  # inside the zone
ENTRY_BOUNDARY_PE = 102.0  # about where the push crosses into the zone (for the pose check below)
ARM_LEVER_M = float(PROFILE["upper_arm_length_m"])  # shoulder -> arm frame (the elbow), m
OVERSHOOT = 1.0 + math.exp(-math.pi * DAMPING_RATIO / math.sqrt(1.0 - DAMPING_RATIO**2))  # 1.046


def _quintic(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def pushing(start: tuple[float, float, float] = START_DEG, push: tuple[float, float, float] = PUSH_DEG,
            passive: bool = False) -> Scenario:  # fmt: skip
    """The simulated patient of these tests: from `start`, the target moves to `push` over 0.5..2 s, holds
    there until 4 s and returns by 5.5 s (smooth, C2). passive: no patient torque at all (the arm's weight only).
    Built on the 'passive' scenario's record, so that it follows its fields."""
    a, b = np.array(start), np.array(push)

    def target(t: float) -> np.ndarray:
        return a + (_quintic((t - 0.5) / 1.5) - _quintic((t - 4.0) / 1.5)) * (b - a)

    start_deg = a.copy()
    start_deg.setflags(write=False)
    return get_scenario("passive")._replace(
        name="push", start_deg=start_deg, target=target, passive=passive, duration_s=6.0
    )


@contextlib.contextmanager
def simulated_patient(scenario: Scenario) -> Iterator[None]:
    """The MuJoCo backend's patient follows `scenario` (whatever scenario name the config gives)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mujoco_backend, "get_scenario", lambda name, seed=0: scenario)
        yield


@contextlib.contextmanager
def failing_law(at_s: float) -> Iterator[None]:
    """The control law raises a ControllerError (KinematicsError) from session time at_s on: the safe state."""
    original = SafetyController.tick

    def tick(self: SafetyController, q: np.ndarray, dq: np.ndarray) -> Any:
        self._test_ticks = getattr(self, "_test_ticks", 0) + 1  # type: ignore[attr-defined]
        if self._test_ticks * self.dt > at_s:  # type: ignore[attr-defined]
            raise KinematicsError("injected fault")
        return original(self, q, dq)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(SafetyController, "tick", tick)
        yield


def config(tmp_path: Path, **overrides: Any) -> SessionConfig:
    fields: dict[str, Any] = {
        "patient": PatientPlacement.from_profile(PROFILE, name="demo"),
        "maps_path": DEMO / "strainmaps.npz",
        "threshold": 2.4,
        "scenario": "passive",  # replaced by simulated_patient
        "duration_s": 7.0,
        "rate_hz": 500.0,
        "realtime": False,
        "log_path": tmp_path / "session.mcap",
        "hold_s": 0.2,
    }
    fields.update(overrides)
    return SessionConfig(**fields)


def arm_positions(q: np.ndarray) -> np.ndarray:
    """(n, 3) m: the arm frame's position for joint positions q (n, 7)."""
    return np.array([ROBOT.arm_pose(x)[1] for x in q])


def joint_log(log: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every tick's (t s from the start, q (n, 7), tau_cmd (n, 7)) from /joint_state (running and holding)."""
    t = log.times_s("/joint_state")
    return t - t[0], log.field("/joint_state", "q"), log.field("/joint_state", "tau_cmd")


def event_time(log: Any, kind: str, reason: str = "") -> float:
    """Session time (s from the start) of the first event of `kind` whose reason contains `reason`."""
    t0 = log.times_s("/joint_state")[0]
    for t, (_, m) in zip(log.times_s("/events"), log.messages["/events"], strict=True):
        if m["kind"] == kind and reason in m["reason"]:
            return float(t - t0)
    raise AssertionError(f"no {kind} event with {reason!r}: {[m for _, m in log.messages['/events']]}")


def hold_drift_bound_m(tau_patient_nm: float, k_pos: float = 800.0, k_rot: float = 30.0) -> float:
    """The largest arm-frame drift of a hold against a patient torque (module docstring), m: the static
    deflection of a PE rotation at the test's SE, with the damped overshoot, and 25 % for the arm's momentum."""
    lever = ARM_LEVER_M * math.sin(math.radians(START_DEG[2]))
    return 1.25 * lever * OVERSHOOT * tau_patient_nm / (k_pos * lever**2 + k_rot)


def uncompensated_sag_m(q: np.ndarray, k_pos: float = 800.0, k_rot: float = 30.0) -> float:
    """The sag of the arm in a hold if its weight were not carried: its weight's moment about the shoulder over
    the hold's stiffness about the shoulder, times the lever, m."""
    segments = arm_segments(PROFILE["body_mass_kg"], PROFILE["upper_arm_length_m"])
    R, p = ROBOT.arm_pose(q)
    F_g, M_g = arm_gravity_wrench(R, p, segments)  # the wrench at the elbow that carries the weight
    moment_at_shoulder = M_g + np.cross(p - np.array(PROFILE["p_base_shoulder_m"]), F_g)
    return ARM_LEVER_M * float(np.linalg.norm(moment_at_shoulder)) / (k_pos * ARM_LEVER_M**2 + k_rot)


# ---------------------------------------------------------------------------------------------------------------
# The demo maps have the zone the simulated patient pushes into


DEMO_MAPS = StrainMapSet.load(DEMO / "strainmaps.npz")
DEMO_FIELD = SafetyField(compute_zones(DEMO_MAPS, 2.4))


def test_the_demo_maps_have_the_zone_the_push_enters() -> None:
    assert not DEMO_FIELD.reference(START_DEG).unsafe
    pushed = DEMO_FIELD.reference(PUSH_DEG)
    assert pushed.unsafe and pushed.alpha[1] < PUSH_DEG[1] - 10.0  # guided back by more than 10 degrees of PE
    for pe in np.arange(START_DEG[1], PUSH_DEG[1], 0.25):  # one zone boundary on the way, near PE 102
        if DEMO_FIELD.reference((START_DEG[0], pe, START_DEG[2])).unsafe:
            assert abs(pe - ENTRY_BOUNDARY_PE) < 2.0
            break
    else:
        raise AssertionError("the push never enters a zone")
    DEMO_FIELD.reset()


# ---------------------------------------------------------------------------------------------------------------
# Guidance in a zone: stiffness flag, K e after the ramp, entries and exits, bounded penetration

K_HIGH_POS, K_HIGH_ROT, K_LOW_POS, K_LOW_ROT = 1200.0, 45.0, 300.0, 10.0  # not the defaults: they must arrive


@pytest.fixture(scope="module")
def guided(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any, SessionConfig]:
    """The push into the zone, with the clinician's stiffness (not the defaults), 7 s at 500 Hz."""
    cfg = config(tmp_path_factory.mktemp("guided"), k_high_pos=K_HIGH_POS, k_high_rot=K_HIGH_ROT,
                 k_low_pos=K_LOW_POS, k_low_rot=K_LOW_ROT)  # fmt: skip
    with simulated_patient(pushing()):
        outcome = run_session(cfg)
    return outcome, read_log(cfg.log_path), cfg


def test_guidance_on_the_demo_maps_enters_and_leaves_the_zone_with_bounded_penetration(guided: Any) -> None:
    outcome, log, _ = guided
    assert outcome.reason == "duration" and not outcome.safe_state
    unsafe = np.array([m["unsafe"] for _, m in log.messages["/safety"]])
    steps = np.diff(unsafe.astype(int))
    assert (steps == 1).sum() == 1 and (steps == -1).sum() == 1  # one entry, one exit, no chattering
    assert 0.2 < unsafe.mean() < 0.8 and not unsafe[0] and not unsafe[-1]
    actual = log.field("/shoulder/angles", "actual")
    raw = log.field("/shoulder/angles", "reference_raw")
    error = log.field("/shoulder/angles", "reference") - actual
    tau = log.field("/shoulder/torques", "tau")
    guided_ticks = np.linalg.norm(error, axis=1) > 0.5
    assert guided_ticks.sum() > 250  # at least half a second guided
    assert np.mean(np.sum(tau[guided_ticks] * error[guided_ticks], axis=1) > 0) > 0.95  # toward the reference
    # penetration: the rotation from the actual pose to the field's safe pose (bound: module docstring)
    frame = DEMO_FIELD_SHOULDER
    depth_rad = np.array([np.linalg.norm(log_so3(frame.ee_pose(r)[0] @ frame.ee_pose(a)[0].T))
                          for a, r in zip(actual, raw, strict=True)])  # fmt: skip
    assert 1.0 < np.degrees(depth_rad.max()) < 4.5, np.degrees(depth_rad.max())  # measured 3.0
    assert actual[:, 1].max() < PUSH_DEG[1] - 10.0  # the patient wanted PE 118


DEMO_FIELD_SHOULDER = ShoulderFrame(np.array(PROFILE["R_base_shoulder"]), np.array(PROFILE["p_base_shoulder_m"]),
                                    PROFILE["upper_arm_length_m"])  # fmt: skip


def _pose_errors(log: Any) -> np.ndarray:
    """(n, 6) e = [p_ref - p_act; log(R_ref R_act^T)] from the logged arm poses."""
    p_act, p_ref = log.field("/arm/actual", "position"), log.field("/arm/reference", "position")
    R_act = Rotation.from_quat(log.field("/arm/actual", "orientation")).as_matrix()
    R_ref = Rotation.from_quat(log.field("/arm/reference", "orientation")).as_matrix()
    rot = np.array([log_so3(a @ b.T) for a, b in zip(R_ref, R_act, strict=True)])
    return np.hstack((p_ref - p_act, rot))


def test_inside_a_zone_the_stiffness_is_high_and_the_wrench_is_the_configured_k_times_the_error(guided: Any) -> None:
    _, log, cfg = guided
    unsafe = np.array([m["unsafe"] for _, m in log.messages["/safety"]])
    high = np.array([m["high_stiffness"] for _, m in log.messages["/wrench"]])
    assert unsafe.sum() > 500 and np.array_equal(high, unsafe)  # the logged flag is "unsafe", tick by tick
    # after the ramp (0.1 s = 50 ticks of unsafe in a row) and where the arm and its reference are nearly at
    # rest, the damping term D (twist_ref - twist_act) is negligible and the wrench is K_high e
    ramp = round(0.1 * cfg.rate_hz)
    settled = np.zeros_like(unsafe)
    run = 0
    for k, u in enumerate(unsafe):
        run = run + 1 if u else 0
        settled[k] = run > ramp
    e = _pose_errors(log)
    q, dq = log.field("/joint_state", "q")[: len(e)], log.field("/joint_state", "dq")[: len(e)]
    twist = np.array([ROBOT.arm_jacobian(a) @ b for a, b in zip(q, dq, strict=True)])
    # the damping term is at most |D| (|twist_act| + |twist_ref|); |D| <= 2 xi sqrt(k): 68.6 N s/m, 13 Nm s/rad
    at_rest = settled & (np.linalg.norm(twist[:, :3], axis=1) < 1e-3) & (np.linalg.norm(twist[:, 3:], axis=1) < 3e-3)
    assert at_rest.sum() > 200, at_rest.sum()
    F = np.hstack((log.field("/wrench", "force"), log.field("/wrench", "torque")))
    K = np.diag([cfg.k_high_pos] * 3 + [cfg.k_high_rot] * 3)
    expected = e[at_rest] @ K.T
    residual = np.linalg.norm(F[at_rest] - expected, axis=1) / np.linalg.norm(expected, axis=1)
    # 3 %: the default K (800 N/m) would be 33 % off; the measured residual (damping, reference motion) is below 1 %
    assert residual.max() < 0.03, residual.max()
    saturated = np.array([m["saturated"] for _, m in log.messages["/wrench"]])
    assert not saturated[at_rest].any()


# ---------------------------------------------------------------------------------------------------------------
# Every session parameter reaches the control law (SessionConfig -> build_controller -> the law's behaviour)


def _q_at(alpha: tuple[float, float, float]) -> np.ndarray:
    R, p = DEMO_FIELD_SHOULDER.ee_pose(np.array(alpha))
    return ROBOT.ik(R, p)


def test_every_session_parameter_reaches_the_control_law(tmp_path: Path) -> None:
    cfg = config(
        tmp_path, k_high_pos=1500.0, k_high_rot=50.0, k_low_pos=250.0, k_low_rot=8.0, force_max_n=12.0,
        moment_max_nm=2.5, torque_limit_fraction=0.3, dtau_max_nm_s=200.0, offset_rate_deg_s=20.0, rate_hz=250.0,
        threshold=2.6, zone_method="tight", mode="fixed_ar", mode_ar_deg=-58.0, rom_pe_deg=(-20.0, 150.0),
    )  # fmt: skip
    law = build_controller(cfg, DEMO_MAPS, ROBOT)
    assert law.dt == pytest.approx(1.0 / 250.0)
    zones = law.field.zones
    assert zones.threshold == 2.6 and zones.method == "tight" and law.field.rom == cfg.rom()
    # the impedance law's both profiles and its caps, by what it computes for a known error
    e_pos, e_rot = np.array([0.001, -0.002, 0.0005]), np.array([0.0, 0.001, -0.002])
    R_err = Rotation.from_rotvec(e_rot).as_matrix()
    for high, (kp, kr) in ((True, (1500.0, 50.0)), (False, (250.0, 8.0))):
        w = law.impedance.wrench(R_err, e_pos, np.zeros(6), np.eye(3), np.zeros(3), np.zeros(6), high=high)
        assert np.allclose(w.F_base, kp * e_pos, rtol=1e-12) and np.allclose(w.M_base, kr * e_rot, rtol=1e-9)
    w = law.impedance.wrench(R_err, 100 * e_pos, np.zeros(6), np.eye(3), np.zeros(3), np.zeros(6), high=True)
    assert w.saturated and np.linalg.norm(w.F_base) == pytest.approx(12.0)
    w = law.impedance.wrench(Rotation.from_rotvec(30 * e_rot).as_matrix(), e_pos, np.zeros(6), np.eye(3),
                             np.zeros(3), np.zeros(6), high=True)  # fmt: skip
    assert w.saturated and np.linalg.norm(w.M_base) == pytest.approx(2.5)
    # the guard: saturation at the fraction of the rated torques, and the rate limit per tick
    tau_rated = np.asarray(ROBOT.tau_max)
    law.guard.reset(0.3 * tau_rated)
    assert np.allclose(law.guard(10 * tau_rated).tau, 0.3 * tau_rated)
    law.guard.reset()
    assert np.allclose(np.abs(law.guard(np.full(7, 50.0)).tau), 200.0 / 250.0)
    law.guard.reset()
    # the mode (AR held at -58) and the offset rate: ticks at a fixed pose inside the zone
    q = _q_at((-40.0, 110.0, 60.0))
    alpha_ref = []
    for _ in range(250):  # 1 s
        r = law.tick(q, np.zeros(7))
        alpha_ref.append(r.alpha_ref)
    assert r.alpha_ref_raw[0] == -58.0 and r.safety.unsafe
    rate = np.abs(np.diff(np.array(alpha_ref), axis=0)).max() * 250.0
    assert 15.0 < rate <= 20.0 + 1e-9, rate  # deg/s: the offset moves at the configured rate, never faster


def test_at_rest_in_a_zone_the_law_commands_exactly_k_high_times_the_error(tmp_path: Path) -> None:
    """The law alone, at a fixed pose inside the zone, at rest: after the offset and the ramp have settled
    (1 s; the reference no longer moves, so its twist has decayed), F = K_high e to rounding."""
    cfg = config(tmp_path, k_high_pos=1100.0, k_high_rot=35.0, force_max_n=150.0, moment_max_nm=30.0)
    law = build_controller(cfg, DEMO_MAPS, ROBOT)
    q = _q_at((-60.0, 106.0, 60.0))
    for _ in range(1000):  # 2 s at 500 Hz
        r = law.tick(q, np.zeros(7))
    assert r.safety.unsafe and not r.wrench.saturated
    e = np.concatenate((r.p_ref - r.p_act, log_so3(r.R_ref @ r.R_act.T)))
    assert np.linalg.norm(e[3:]) > np.radians(1.0)  # guided by more than a degree
    K = np.diag([1100.0] * 3 + [35.0] * 3)
    assert np.allclose(np.concatenate((r.wrench.F_base, r.wrench.M_base)), K @ e, rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------------------------------------------------------
# What the arm does in the safe state and in pause


@pytest.fixture(scope="module")
def held_pulling(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    """The safe state at 1.5 s (a ControllerError in the law), while the patient pulls into the zone; hold 1 s."""
    cfg = config(tmp_path_factory.mktemp("held"), duration_s=5.0, hold_s=1.0)
    with simulated_patient(pushing()), failing_law(1.5):
        outcome = run_session(cfg)
    return outcome, read_log(cfg.log_path)


@pytest.fixture(scope="module")
def held_passive(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    """The same with a passive patient (the arm's weight only), at a safe pose."""
    cfg = config(tmp_path_factory.mktemp("passive"), duration_s=5.0, hold_s=1.0)
    with simulated_patient(pushing(passive=True)), failing_law(1.5):
        outcome = run_session(cfg)
    return outcome, read_log(cfg.log_path)


def _hold_checks(log: Any, t_entry: float, t_end: float) -> tuple[float, np.ndarray]:
    """The arm's largest drift (m) from its pose at t_entry until t_end, and the joint commands then."""
    t, q, tau = joint_log(log)
    k0, k1 = int(np.searchsorted(t, t_entry)), int(np.searchsorted(t, t_end))
    p = arm_positions(q[k0:k1])
    # torque steps per tick, into the hold and within it: the guard's rate limit (1 Nm per 2 ms tick)
    assert np.abs(np.diff(tau[k0 - 1 : k1], axis=0)).max() <= 500.0 * 0.002 + 1e-9
    return float(np.linalg.norm(p - p[0], axis=1).max()), tau[k0:k1]


def test_the_safe_state_holds_the_pose_against_the_patient(held_pulling: tuple[Any, Any]) -> None:
    outcome, log = held_pulling
    assert outcome.safe_state and outcome.reason == "KinematicsError: injected fault"
    t_entry = event_time(log, "safe_state", "injected fault")
    assert t_entry == pytest.approx(1.5, abs=0.01)
    assert outcome.duration_s == pytest.approx(t_entry + 1.0, abs=0.01)  # held for hold_s, then stopped
    drift, _ = _hold_checks(log, t_entry, t_entry + 1.0)
    t_truth = log.times_s("/patient/truth") - log.times_s("/joint_state")[0]
    tau_patient = np.linalg.norm(log.field("/patient/truth", "tau_patient"), axis=1)[t_truth >= t_entry].max()
    assert tau_patient > 3.0  # the patient did pull during the hold (measured 4.9 Nm)
    assert drift <= hold_drift_bound_m(tau_patient), (drift, hold_drift_bound_m(tau_patient))  # 19.9 mm


def test_the_safe_state_carries_the_arms_weight_and_does_not_let_it_sag(held_passive: tuple[Any, Any]) -> None:
    outcome, log = held_passive
    assert outcome.safe_state
    t_entry = event_time(log, "safe_state", "injected fault")
    drift, tau = _hold_checks(log, t_entry, t_entry + 1.0)
    t, q, _ = joint_log(log)
    q_entry = q[int(np.searchsorted(t, t_entry))]
    assert drift < 0.1 * uncompensated_sag_m(q_entry), (drift, uncompensated_sag_m(q_entry))  # measured 0.04 mm
    # and the command is the arm's weight: J^T [F_g; M_g] at the held pose (no impedance load at rest)
    segments = arm_segments(PROFILE["body_mass_kg"], PROFILE["upper_arm_length_m"])
    R, p = ROBOT.arm_pose(q_entry)
    F_g, M_g = arm_gravity_wrench(R, p, segments)
    weight = ROBOT.arm_jacobian(q_entry).T @ np.concatenate((F_g, M_g))
    assert np.abs(tau[-1] - weight).max() < 0.05 * np.abs(weight).max()


def test_while_safe_the_command_is_exactly_the_arms_weight(held_passive: tuple[Any, Any]) -> None:
    """Running, at a safe pose: zero impedance wrench, and the command's wrench at the arm frame is exactly the
    arm's weight (F_g the de Leva weight) and, when the null-space law is on by default (NullSpaceConfig), its friction
    term: tau = J^T (F_g, M_g) + tau_ns + tau_friction, where the null-space torque tau_ns does no work in task
    space and tau_friction = J^T W_f cancels the joints' friction's reaction to the self-motion
    (controller.control.null_space; recomputed here from the logged q, dq), so Lambda J M^-1 tau = (F_g, M_g) + W_f;
    and the arm stays put."""
    _, log = held_passive
    n = len(log.messages["/wrench"])
    force = log.field("/wrench", "force")
    F_g, M_g = log.field("/wrench", "gravity_force"), log.field("/wrench", "gravity_torque")
    segments = arm_segments(PROFILE["body_mass_kg"], PROFILE["upper_arm_length_m"])
    assert np.allclose(F_g[:, 2], 9.81 * segments.mass_kg, rtol=1e-3) and np.allclose(F_g[:, :2], 0.0)
    q, tau = log.field("/joint_state", "q")[:n], log.field("/joint_state", "tau_cmd")[:n]
    settled = slice(250, n)  # after the guard's start ramp (0.1 s) and the sag it lets happen
    assert np.abs(force[settled]).max() == 0.0
    # to the log's precision (controller.control.log_precision): half a step of tau_cmd through Lambda J M^-1, and
    # half a step of F_g, M_g; a missing or wrong weight is off by up to the whole 36 N
    tau_step = 0.5 * 10.0 ** -DECIMALS["/joint_state"]["tau_cmd"]
    wrench_step = 0.5 * 10.0 ** -min(DECIMALS["/wrench"]["gravity_force"], DECIMALS["/wrench"]["gravity_torque"])
    dq_step = 0.5 * 10.0 ** -DECIMALS["/joint_state"]["dq"]
    dq = log.field("/joint_state", "dq")[:n]
    ns = NullSpaceConfig()
    # |d tau_f / d dq_n|: the logged dq's rounding through the friction term (none when the law is off)
    slope = ns.friction_viscous_nm_s_rad + ns.friction_coulomb_nm / ns.friction_speed_rad_s if ns.enabled else 0.0
    friction_n = []
    for x, v, t, f, m in zip(q[settled], dq[settled], tau[settled], F_g[settled], M_g[settled], strict=True):
        J, Minv = ROBOT.arm_jacobian(x), ROBOT.mass_inverse(x)
        to_wrench = np.linalg.solve(J @ Minv @ J.T, J @ Minv)  # (6, 7): Lambda J M^-1
        W_f = to_wrench @ friction_reaction_torque(v, J, Minv, ns)[0] if ns.enabled else np.zeros(6)
        N = np.eye(7) - Minv @ J.T @ to_wrench  # dq -> dq_n
        bound = np.abs(to_wrench).sum(axis=1) * tau_step + wrench_step + 1e-9
        bound += np.abs(to_wrench) @ (slope * (np.abs(N) @ np.full(7, dq_step)))
        assert (np.abs(to_wrench @ t - np.concatenate((f, m)) - W_f) <= bound).all()
        friction_n.append(float(np.linalg.norm(W_f[:3])))
    assert max(friction_n) < 2.0  # N, measured 1.0: the friction term is small beside the weight (36 N)
    p = arm_positions(q[settled])
    assert np.linalg.norm(p - p[0], axis=1).max() < 0.1 * uncompensated_sag_m(q[250])  # the arm stays put


def test_pause_holds_the_pose_and_resume_gives_the_motion_back(tmp_path: Path) -> None:
    cfg = config(tmp_path, duration_s=3.5, hold_s=0.2)
    plan = {1.2: "pause", 2.2: "resume"}  # paused while the patient pushes toward PE 118
    pending: list[dict[str, Any]] = []

    def on_tick(t_s: float, result: Any) -> None:
        for at in [at for at in plan if t_s >= at]:
            pending.append({"command": plan.pop(at)})  # taken by the loop's next poll

    def poll(self: Any) -> list[dict[str, Any]]:
        taken = pending[:]
        pending.clear()
        return taken

    # the commands as the receiver hands them to the loop (their transport is tested in test_control_session.py)
    with simulated_patient(pushing()), pytest.MonkeyPatch.context() as mp:
        mp.setattr(telemetry.CommandReceiver, "poll", poll)
        outcome = run_session(cfg, on_tick=on_tick)
    assert outcome.reason == "duration" and not outcome.safe_state
    log = read_log(cfg.log_path)
    t_pause, t_resume = event_time(log, "command", "pause"), event_time(log, "command", "resume")
    assert 1.2 <= t_pause < 1.25 and 2.2 <= t_resume < 2.25
    drift, _ = _hold_checks(log, t_pause, t_resume)
    t_truth = log.times_s("/patient/truth") - log.times_s("/joint_state")[0]
    pulled = (t_truth >= t_pause) & (t_truth < t_resume)
    tau_patient = np.linalg.norm(log.field("/patient/truth", "tau_patient"), axis=1)[pulled].max()
    assert tau_patient > 3.0 and drift <= hold_drift_bound_m(tau_patient), (drift, tau_patient)
    # after resume the control law runs again (every tick logged by it), and the patient moves again
    t_law = log.times_s("/shoulder/angles") - log.times_s("/joint_state")[0]
    assert not ((t_law > t_pause + 0.002) & (t_law < t_resume)).any()  # paused: the law did not run
    assert ((t_law > t_resume) & (t_law <= 3.5)).sum() >= (3.5 - 2.25) * 500
    t, q, _ = joint_log(log)
    k = int(np.searchsorted(t, t_resume))
    p = arm_positions(q[k : k + 250])
    assert np.linalg.norm(p - p[0], axis=1).max() > drift


# ---------------------------------------------------------------------------------------------------------------
# The joint-speed check: a measured speed above twice the rated one


class SpeedFault:
    """A real MuJoCo backend whose measured speed of one joint reads `factor` times the rated speed for `ticks`
    ticks from tick `after` on (the simulation itself is not disturbed)."""

    def __init__(self, cfg: SessionConfig, factor: float, joint: int = 3, after: int = 200, ticks: int = 5) -> None:
        self.inner = make_backend(cfg)
        self.dt = self.inner.dt
        self.factor, self.joint, self.after, self.ticks, self.n = factor, joint, after, ticks, 0

    def read_state(self) -> Any:
        st = self.inner.read_state()
        if self.after <= self.n < self.after + self.ticks:
            dq = np.array(st.dq, dtype=float)
            dq[self.joint] = self.factor * float(ROBOT.dq_max[self.joint])
            return st._replace(dq=dq)
        return st

    def send_command(self, tau: np.ndarray) -> None:
        self.inner.send_command(tau)

    def step(self) -> None:
        self.n += 1
        self.inner.step()

    def close(self) -> None:
        self.inner.close()


SPEED_REASON = "robot state out of range: joint speeds"  # the check's own reason, no other error says it


def test_a_joint_speed_just_above_twice_the_rated_one_stops_at_once(tmp_path: Path) -> None:
    cfg = config(tmp_path, duration_s=1.0)
    with simulated_patient(pushing(passive=True)):
        outcome = run_session(cfg, backend=SpeedFault(cfg, factor=2.0 * (1 + 1e-6)))
    assert outcome.safe_state and outcome.reason.startswith(SPEED_REASON), outcome.reason
    assert outcome.ticks == 200  # stopped on the tick it was measured, without a hold
    events = [m for _, m in read_log(cfg.log_path).messages["/events"]]
    assert [e["reason"] for e in events if e["kind"] == "safe_state"] == [outcome.reason]


def test_a_joint_speed_just_below_twice_the_rated_one_is_not_a_fault(tmp_path: Path) -> None:
    cfg = config(tmp_path, duration_s=1.0)
    with simulated_patient(pushing(passive=True)):
        outcome = run_session(cfg, backend=SpeedFault(cfg, factor=2.0 * (1 - 1e-6)))
    assert outcome.reason == "duration" and not outcome.safe_state, outcome.reason


# ---------------------------------------------------------------------------------------------------------------
# Zone boundaries: inside is strictly < 1, a point exactly on the ellipse is safe


def test_a_point_exactly_on_an_ellipse_is_safe_and_just_inside_is_not() -> None:
    # semi-axes 8 and 4 (powers of two, axis-aligned): the quadratic form is exactly 1 on these points
    e = Ellipse.from_axes([60.0, 40.0], 8.0, 4.0, 0.0)
    on = [[68.0, 40.0], [52.0, 40.0], [60.0, 44.0], [60.0, 36.0]]
    just_inside = [[math.nextafter(68.0, 60.0), 40.0], [60.0, math.nextafter(44.0, 40.0)]]
    safe_set = MapSafeSet([e], (-20.0, 156.0, 0.0, 140.0))
    ar = np.array([-4.0, 0.0])
    zones = ZoneSet(ar=ar, pe=np.arange(-20.0, 157.0, 4.0), se=np.arange(0.0, 141.0, 4.0), threshold=2.4,
                    method="mvee", zones=((e,), (e,)))  # fmt: skip
    field = SafetyField(zones, hysteresis=False)
    for p in on:
        assert e.value(p) == 1.0
        assert not e.contains(p) and safe_set.containing(*p) == []
        r = field.reference([-2.0, *p])
        assert not r.unsafe and np.array_equal(r.alpha, [-2.0, *p])
    for p in just_inside:
        assert e.value(p) < 1.0
        assert e.contains(p) and safe_set.containing(*p) == [0]
        assert field.reference([-2.0, *p]).unsafe


# ---------------------------------------------------------------------------------------------------------------
# The log at a kill: complete when the control process dies; at most the last 0.25 s lost when its writer dies too

KILLED_SESSION = """
import json, os, signal, sys
from pathlib import Path
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.session import run_session

def main():
    log, whole_group, out = Path(sys.argv[1]), sys.argv[2] == "1", Path(sys.argv[3])
    profile = json.loads(Path("profiles/demo/patient.json").read_text())
    cfg = SessionConfig(patient=PatientPlacement.from_profile(profile, name="demo"), scenario="passive",
                        maps_path=Path("profiles/demo/strainmaps.npz"), threshold=2.4, duration_s=30.0,
                        rate_hz=500.0, realtime=False, log_path=log)
    ticks = 0
    def on_tick(t_s, result):
        nonlocal ticks
        ticks += 1
        if t_s >= 1.5:  # the tick was handed to the log; now the process (or its whole group) dies
            out.write_text(json.dumps({"ticks": ticks, "t_s": t_s}))
            os.killpg(0, signal.SIGKILL) if whole_group else os.kill(os.getpid(), signal.SIGKILL)
    run_session(cfg, on_tick=on_tick)

if __name__ == "__main__":
    main()
"""


# whole_group: the writer must have kept up with the session to within its 0.25 s flush interval, which a busy
# neighbour can stop it doing (seen once in a serial run on the loaded machine: 375 of 751 ticks lost); the other
# case waits for the writer
@pytest.mark.parametrize("whole_group", [False, pytest.param(True, marks=pytest.mark.exclusive_cpu)])
def test_a_kill_loses_at_most_the_last_quarter_second_of_the_log(tmp_path: Path, whole_group: bool) -> None:
    log_path, out = tmp_path / "killed.mcap", tmp_path / "at_kill.json"
    script = tmp_path / "killed_session.py"
    script.write_text(KILLED_SESSION)
    proc = subprocess.Popen([sys.executable, str(script), str(log_path), str(int(whole_group)), str(out)],
                            cwd=REPO, start_new_session=True, env={**os.environ, "PYTHONPATH": str(REPO)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        proc.wait(timeout=120)
        deadline = time.monotonic() + 30  # the writer finishes the file after the control process died
        while not whole_group and time.monotonic() < deadline and read_log(log_path).truncated:
            time.sleep(0.1)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    at_kill = json.loads(out.read_text())
    log = read_log(log_path)
    assert log.truncated == whole_group
    t = log.times_s("/shoulder/angles")
    logged = len(t)
    if whole_group:  # the writer died too: only its unflushed last interval (0.25 s of session) is lost
        assert at_kill["ticks"] - logged <= 0.25 * 500 + 1, (at_kill, logged)
        assert at_kill["t_s"] - (t[-1] - t[0]) <= 0.25 + 0.002 + 1e-9
    else:  # every tick handed to the log before the kill is in it
        assert logged == at_kill["ticks"], (at_kill, logged)


# ---------------------------------------------------------------------------------------------------------------
# Telemetry never blocks: a listener that is bound but never reads


@pytest.mark.exclusive_cpu  # bounds on the time.perf_counter() of each publish
def test_telemetry_to_a_listener_that_never_reads_never_blocks() -> None:
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # full after a couple of messages
    listener.bind(("127.0.0.1", 0))
    pub = TelemetryPublisher(listener.getsockname(), rate_hz=50.0, key=new_key())
    durations = []
    try:
        for k in range(30000):  # 60 s at 500 Hz: 3000 messages of 4 kB, far beyond the listener's buffer
            t = k * 0.002
            if pub.due(t):
                t0 = time.perf_counter()
                pub.publish(t, {"t": t, "payload": "x" * 4000})
                durations.append(time.perf_counter() - t0)
    finally:
        pub.close()
        listener.close()
    assert pub.sent + pub.dropped == 3000
    # a call that waited for the reader would never return; one that returns at once takes microseconds. The
    # bound: the median well under 1 % of the 2 ms tick, and the total under 2 % of the 60 s of session time.
    assert float(np.median(durations)) < 20e-6 and sum(durations) < 1.2, (np.median(durations), sum(durations))


def test_unsafe_on_either_adjacent_map_is_unsafe() -> None:
    """High stiffness when the pose is in a zone on either adjacent map with weight (thesis II.C), whichever."""
    e = Ellipse.from_axes([60.0, 40.0], 8.0, 4.0, 0.0)
    grid: dict[str, Any] = {"pe": np.arange(-20.0, 157.0, 4.0), "se": np.arange(0.0, 141.0, 4.0), "threshold": 2.4,
                            "method": "mvee"}  # fmt: skip
    for per_map, ar in (((e,), ()), ((), (e,))):
        field = SafetyField(ZoneSet(ar=np.array([-4.0, 0.0]), zones=(per_map, ar), **grid))
        r = field.reference([-1.0, 60.0, 40.0])  # weights 0.25 and 0.75
        assert r.unsafe and [m.unsafe for m in r.maps] == [bool(per_map), bool(ar)]


def test_missing_reference_data_fails_where_it_is_required(monkeypatch: pytest.MonkeyPatch) -> None:
    """CUFFGUARD_REQUIRE_REFERENCE=1 (CI): a test that needs ../shared/reference fails instead of skipping."""
    from conftest import _reference_missing  # type: ignore[import-not-found, unused-ignore]

    monkeypatch.setenv("CUFFGUARD_REQUIRE_REFERENCE", "1")
    with pytest.raises(pytest.fail.Exception, match="requires it"):
        _reference_missing("not found")
    monkeypatch.delenv("CUFFGUARD_REQUIRE_REFERENCE")
    with pytest.raises(pytest.skip.Exception, match="not found"):
        _reference_missing("not found")


# ---------------------------------------------------------------------------------------------------------------
# Real-time scheduling: each condition its own test (tests/test_control_units.py had one test with branches)

SCHEDULING_PROBE = """
import json, os, subprocess, sys
from controller.control.scheduling import enter_realtime, leave_realtime
if sys.argv[2] == "deny":  # as without CAP_SYS_NICE or an rtprio limit
    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")
    os.sched_setscheduler = refuse
got = enter_realtime(int(sys.argv[1]))
policy = os.sched_getscheduler(0)
child = subprocess.run([sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"],
                       capture_output=True, text=True, check=True).stdout.strip()
leave_realtime()
print(json.dumps([got, policy, int(child), os.sched_getscheduler(0)]))
"""


def _scheduling(priority: int, permission: str = "as is") -> list[Any]:
    out = subprocess.run([sys.executable, "-c", SCHEDULING_PROBE, str(priority), permission], capture_output=True,
                         text=True, check=True, cwd=REPO).stdout  # fmt: skip
    return list(json.loads(out))


def _fifo_permitted() -> bool:
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def test_real_time_priority_zero_is_normal_scheduling() -> None:
    assert _scheduling(0) == ["normal (real-time priority off)", os.SCHED_OTHER, os.SCHED_OTHER, os.SCHED_OTHER]


@pytest.mark.skipif(not _fifo_permitted(), reason="SCHED_FIFO is not permitted here (needs CAP_SYS_NICE or rtprio)")
def test_real_time_loop_runs_under_sched_fifo_and_its_children_normally() -> None:
    got, policy, child, after = _scheduling(50)
    assert got == "SCHED_FIFO 50" and policy == os.SCHED_FIFO | os.SCHED_RESET_ON_FORK
    assert child == os.SCHED_OTHER and after == os.SCHED_OTHER  # what it starts, and itself afterwards


def test_without_permission_the_loop_says_so_and_runs_normally() -> None:
    got, policy, child, after = _scheduling(50, "deny")
    assert got.startswith("normal (no permission for SCHED_FIFO") and policy == os.SCHED_OTHER
    assert child == os.SCHED_OTHER and after == os.SCHED_OTHER
