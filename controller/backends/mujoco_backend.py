"""MujocoBackend: the stand-in robot, a simulated patient in the brace, under torque control.

Every step(): the patient's intention torque (scenario target, patient.Intention) on the shoulder
hinges, the last command plus the robot's gravity compensation on the motors, then physics substeps
(scene.physics_substeps) to the next control period; realtime=True then sleeps to the wall clock.
Much faster than real time otherwise. Units: s, rad, rad/s, Nm at the backend interface (Backend);
truth() reports the patient side in degrees, as alpha = [AR, PE, SE].
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from controller.arm import arm_segments
from controller.backends.base import RobotState
from controller.backends.patient import PASSIVE, Intention
from controller.backends.patient_drive import PatientDrive, Persistence
from controller.backends.scenarios import get_scenario
from controller.backends.scene import ARM_JOINTS, SceneSpec, physics_substeps, scene_xml
from controller.backends.start_pose import start_joint_positions
from controller.errors import BackendError, KinematicsError
from controller.robot.brace import DEFAULT_BRACE, BraceMount
from controller.robot.description import JOINTS, N_JOINTS, TAU_MAX
from controller.robot.model import RobotModel
from controller.rotations import log_so3
from controller.shoulder import ShoulderFrame

MIN_RATE_HZ, MAX_RATE_HZ = 50.0, 2000.0
_ALPHA_FROM_QPOS = (2, 0, 1)  # alpha [AR, PE, SE] = qpos_arm[[2, 0, 1]] (qpos_arm = [PE, SE, AR])
_QPOS_FROM_ALPHA = (1, 2, 0)


class MujocoBackend:
    """The MuJoCo stand-in (a Backend). The robot starts at the IK solution of the scenario's start pose.

    R_base_shoulder (3, 3), p_base_shoulder (3,) m, upper_arm_length_m, body_mass_kg: the patient
    profile; scenario: one of scenarios.SCENARIOS; rate_hz: control rate (50..2000); realtime: sleep to
    the wall clock in step(); seed: varies the scenario; intention: the patient's pull and effort bound
    (tau_max, Nm; default patient.Intention()); persistence: how long they push when held before giving up
    (patient_drive.Persistence). BackendError on bad input, RobotError if unreachable.
    """

    def __init__(
        self,
        R_base_shoulder: object,
        p_base_shoulder: object,
        upper_arm_length_m: float,
        body_mass_kg: float,
        scenario: str,
        rate_hz: float,
        realtime: bool = False,
        seed: int = 0,
        brace: BraceMount = DEFAULT_BRACE,
        intention: Intention | None = None,
        persistence: Persistence | None = None,
    ) -> None:
        rate = float(rate_hz)
        if not (math.isfinite(rate) and MIN_RATE_HZ <= rate <= MAX_RATE_HZ):
            raise BackendError(f"rate_hz must be in [{MIN_RATE_HZ:g}, {MAX_RATE_HZ:g}] Hz, got {rate_hz!r}")
        self._scenario = get_scenario(scenario, seed)
        self._segments = arm_segments(body_mass_kg, upper_arm_length_m)
        try:
            self._shoulder = ShoulderFrame(R_base_shoulder, p_base_shoulder, self._segments.upper_arm_length_m)
        except KinematicsError as exc:
            raise BackendError(f"bad shoulder placement: {exc}") from exc
        self._intention = PASSIVE if self._scenario.passive else (intention or Intention())
        self._persistence = persistence or Persistence()
        self._dt = 1.0 / rate
        self._n_sub = physics_substeps(self._dt)
        self._robot = RobotModel(brace)
        spec = SceneSpec(
            self._shoulder.R_base_shoulder,
            self._shoulder.p_base_shoulder,
            self._segments,
            brace,
            self._dt / self._n_sub,
        )
        self._model = mujoco.MjModel.from_xml_string(scene_xml(spec))
        self._data = mujoco.MjData(self._model)
        self._qadr = np.array([self._model.joint(j.name).qposadr[0] for j in JOINTS])  # (7,)
        self._vadr = np.array([self._model.joint(j.name).dofadr[0] for j in JOINTS])  # (7,)
        self._arm_qadr = np.array([self._model.joint(n).qposadr[0] for n in ARM_JOINTS])  # (3,)
        self._arm_vadr = np.array([self._model.joint(n).dofadr[0] for n in ARM_JOINTS])  # (3,)
        self._site_arm = self._model.site("arm").id
        self._site_elbow = self._model.site("elbow").id
        self._eq_rows = np.zeros(0, dtype=int)
        self._realtime = bool(realtime)
        self._reset()

    @classmethod
    def from_profile(cls, profile: Mapping[str, Any], scenario: str, rate_hz: float, **kwargs: Any) -> MujocoBackend:
        """From a profile dict with the fields of profiles/demo/patient.json."""
        try:
            return cls(
                profile["R_base_shoulder"],
                profile["p_base_shoulder_m"],
                profile["upper_arm_length_m"],
                profile["body_mass_kg"],
                scenario,
                rate_hz,
                **kwargs,
            )
        except KeyError as exc:
            raise BackendError(f"profile lacks the field {exc}") from exc

    def _reset(self) -> None:
        start = self._scenario.start_deg
        self._q0 = start_joint_positions(self._shoulder, self._robot, start)  # the server checks the same at creation
        self._q0.setflags(write=False)
        d = self._data
        d.qpos[self._qadr] = self._q0
        d.qpos[self._arm_qadr] = np.radians(start)[list(_QPOS_FROM_ALPHA)]
        mujoco.mj_forward(self._model, d)
        self._t = 0.0
        self._tau_cmd = np.zeros(N_JOINTS)
        self._tau_patient = np.zeros(3)  # [AR, PE, SE] Nm
        self._closed = False
        self._wall0 = time.perf_counter()
        self._steps = 0
        sc = self._scenario
        self._drive = PatientDrive(sc.start_deg, sc.moves, self._intention, self._persistence) if sc.moves else None

    # --- Backend -----------------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period, s."""
        return self._dt

    def read_state(self) -> RobotState:
        """t s, q (7,) rad, dq (7,) rad/s, tau_measured (7,) Nm (total motor torque incl. gravity compensation)."""
        d = self._data
        return RobotState(
            self._t, d.qpos[self._qadr].copy(), d.qvel[self._vadr].copy(), d.qfrc_actuator[self._vadr].copy()
        )

    def send_command(self, tau_cmd: object) -> None:
        """Joint torques tau_cmd (7,) Nm on top of gravity compensation. BackendError if not 7 finite
        numbers or beyond the datasheet torque limits (the command is refused, the last one stays)."""
        if self._closed:
            raise BackendError("the backend is closed")
        try:
            tau = np.array(tau_cmd, dtype=float)
        except (TypeError, ValueError) as exc:
            raise BackendError(f"tau_cmd must be {N_JOINTS} numbers in Nm: {exc}") from exc
        if tau.shape != (N_JOINTS,) or not np.isfinite(tau).all():
            raise BackendError(f"tau_cmd must be {N_JOINTS} finite numbers in Nm, got {tau_cmd!r}")
        over = np.flatnonzero(np.abs(tau) > TAU_MAX)
        if over.size:
            i = int(over[0])
            raise BackendError(
                f"tau_cmd[{i}] = {tau[i]:.4g} Nm beyond the limit of {JOINTS[i].name}: +-{TAU_MAX[i]:g} Nm"
            )
        self._tau_cmd = tau

    def step(self) -> None:
        """Advance one control period: patient torques, command + gravity compensation, physics substeps."""
        if self._closed:
            raise BackendError("the backend is closed")
        m, d = self._model, self._data
        if self._steps == 0:
            self._wall0 = time.perf_counter()  # real time runs from the first step, not from construction
        alpha, dalpha = self._alpha()
        if self._drive is not None:
            self._tau_patient = self._drive.torque(self._t, self._dt, alpha, dalpha)
        else:
            self._tau_patient = self._intention.torque(alpha, dalpha, self._scenario.target(self._t))
        d.qfrc_applied[self._arm_vadr] = self._tau_patient[list(_QPOS_FROM_ALPHA)]
        d.ctrl[:] = self._tau_cmd
        for _ in range(self._n_sub):
            mujoco.mj_step(m, d)
        self._steps += 1
        self._t = self._steps * self._dt
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            raise BackendError(f"the simulation diverged at t = {self._t:.4f} s")
        if self._realtime:
            delay = self._wall0 + self._t - time.perf_counter()
            if delay > 0.0:
                time.sleep(delay)

    def close(self) -> None:
        """Mark the backend closed; further step() or send_command() raise BackendError."""
        self._closed = True

    # --- extras ------------------------------------------------------------------------------------
    @property
    def robot(self) -> RobotModel:
        """The Pinocchio model of the simulated robot (the same description)."""
        return self._robot

    @property
    def shoulder(self) -> ShoulderFrame:
        """The patient's shoulder frame, length_ee = the upper-arm length (EE = the arm frame at the elbow)."""
        return self._shoulder

    @property
    def q0(self) -> np.ndarray:
        """(7,) rad: the start configuration (IK of the scenario's start pose), read-only."""
        return self._q0

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return self._n_sub

    def _alpha(self) -> tuple[np.ndarray, np.ndarray]:
        """True alpha (3,) deg and its rate (3,) deg/s, [AR, PE, SE]."""
        d = self._data
        alpha = np.degrees(d.qpos[self._arm_qadr][list(_ALPHA_FROM_QPOS)])
        dalpha = np.degrees(d.qvel[self._arm_vadr][list(_ALPHA_FROM_QPOS)])
        return alpha, dalpha

    def truth(self) -> dict[str, Any]:
        """The simulation's ground truth for logs and tests.

        t s; alpha_deg (3,) and dalpha_deg_s (3,) [AR, PE, SE]; target_deg (3,), the patient's goal of the
        moment; gave_up: the moves they abandoned because they were held; tau_patient_Nm (3,)
        [AR, PE, SE] applied during the last step; coupling_error_m and coupling_error_rad between the
        brace's arm frame and the patient's elbow frame; coupling_force_N (3,) in {base}, the force of
        the brace on the arm.
        """
        d = self._data
        alpha, dalpha = self._alpha()
        p_err = d.site_xpos[self._site_arm] - d.site_xpos[self._site_elbow]
        R_arm = d.site_xmat[self._site_arm].reshape(3, 3)
        R_elbow = d.site_xmat[self._site_elbow].reshape(3, 3)
        return {
            "t": self._t,
            "alpha_deg": alpha,
            "dalpha_deg_s": dalpha,
            "target_deg": self._drive.goal_deg.copy() if self._drive else self._scenario.target(self._t),
            "gave_up": self._drive.gave_up if self._drive else 0,
            "tau_patient_Nm": self._tau_patient.copy(),
            "coupling_error_m": float(np.linalg.norm(p_err)),
            "coupling_error_rad": float(np.linalg.norm(log_so3(R_elbow.T @ R_arm))),
            "coupling_force_N": self._coupling_force(),
        }

    def _coupling_force(self) -> np.ndarray:
        """(3,) N in {base}: the weld's translational constraint force on the patient's arm (elbow)."""
        d = self._data
        rows = np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        if rows.size < 3:
            return np.zeros(3)
        # weld rows: 3 translational (residual site1 - site2 in the world frame, Jacobian jac1 - jac2)
        # then 3 rotational; the arm carries site2, so the force on it is -efc_force of those rows.
        return -np.array(d.efc_force[rows[:3]])
