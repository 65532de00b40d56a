"""SafetyController: the pure per-tick controller, (robot state, dt) -> joint-torque command, in plain numpy.

Every tick (thesis II.B-C):
    q, dq -> arm pose x_a (robot model) and twist J dq
    x_a -> alpha (ShoulderFrame.angles, B.2, with the previous PE as the pole hint)
    alpha -> safety reference (SafetyField on the exercise mode's input)
    reference offset alpha_r - alpha, smoothed (speed and acceleration limited) -> alpha_r -> x_r: the
        actual pose turned about the shoulder by the rotation from alpha to alpha_r (B.1), and its twist
        (finite difference relative to the arm's, low-passed over twist_filter_s, 20 ms)
    F_imp = K (x_r - x_a) + D (xdot_r - xdot_a), K high when unsafe on either adjacent map (ramped between
        the profiles over stiffness_ramp_s, 0.1 s, so a zone entry or exit does not step the torque), saturated
    tau = J^T (F_imp + F_g) + tau_ns + tau_friction + tau_stops, F_g the arm's gravity compensation, tau_ns the
        null-space torque (controller.control.null_space: posture, damping, joint limits and singularities,
        dynamically consistent, so it does no work in task space), tau_friction the cancellation of the joints'
        friction's reaction to the self-motion (a task-space torque: without it the turning elbow pushes the arm),
        tau_stops the soft end stops in the last degrees before each joint limit (controller.control.joint_stops:
        felt by the patient, on purpose, before the robot's own limit stops it)
    tau -> CommandGuard (finite, saturated, rate-limited, within rated torques)
The command is on top of the robot's own gravity and dynamics compensation (KUKA FRI torque mode; the MuJoCo
backend does the same).

The smoothing is on the guiding offset alpha_r - alpha, not on alpha_r: while the pose is safe the offset is
zero and the wrench is zero however fast the patient moves. When a zone is entered, the zones change, or the
reference switches side (controller.safety), the offset approaches the field's with time constant
`offset_time_constant_s` (50 ms), at most `offset_rate_deg_s` (60 deg/s) and with at most `offset_accel_deg_s2`
(1200 deg/s^2): its velocity, and so the damping term's reference twist, has no steps. Together with the stiffness
ramp and the guard's torque-rate limit this bounds the change of the guiding torque per tick (tested).

Errors (ControllerError subclasses: a non-rotation or non-finite state, a bad command) propagate: the control
process turns them into its safe state.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np

from controller.control.guard import CommandGuard
from controller.control.joint_stops import JointStops
from controller.control.modes import ExerciseMode
from controller.control.null_space import NullSpaceController
from controller.control.strain_probe import StrainProbe
from controller.impedance import ImpedanceLaw, Wrench
from controller.rotations import log_so3
from controller.safety import SafetyField, SafetyReference
from controller.shoulder import ShoulderFrame

# (R_base_arm, p_base_arm) -> (F_base N, M_base Nm): the wrench at the arm frame that carries the arm's weight
ArmGravity = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class ArmKinematics(Protocol):
    """What the controller needs of the robot model: the arm (brace) frame pose and Jacobian."""

    def arm_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def arm_jacobian(self, q: np.ndarray) -> np.ndarray: ...


class TickResult(NamedTuple):
    """Everything one tick computed (for the command, the log and the telemetry). Angles in degrees."""

    tau_cmd: np.ndarray  # (7,) Nm, as guarded
    alpha: np.ndarray  # (3,) actual [AR, PE, SE]
    alpha_ref: np.ndarray  # (3,) tracked reference (smoothed offset)
    alpha_ref_raw: np.ndarray  # (3,) the safety field's reference
    safety: SafetyReference
    R_act: np.ndarray
    p_act: np.ndarray
    R_ref: np.ndarray
    p_ref: np.ndarray
    wrench: Wrench  # impedance wrench on the arm, base frame
    F_g: np.ndarray  # (3,) N arm-gravity compensation force
    M_g: np.ndarray  # (3,) Nm
    saturated: bool  # the wrench or the joint command was saturated
    rate_limited: bool
    tau_null: np.ndarray  # (7,) Nm null-space torque tau_ns in tau_cmd (before the guard), zeros without one
    tau_friction: np.ndarray  # (7,) Nm the null-space law's tau_friction in tau_cmd (before the guard), or zeros
    tau_stops: np.ndarray  # (7,) Nm the soft end stops' torque in tau_cmd (before the guard), zeros without them


class SafetyController:
    """The control law of a session. dt: control period (s). The guiding offset's smoothing: time constant
    (s), largest speed (deg/s) and acceleration (deg/s^2) per angle; stiffness_ramp_s: time to move between
    the stiffness profiles; twist_filter_s: low-pass time constant of the reference twist; null_space: the
    torque that holds the arm's self-motion (None: none); joint_stops: the soft end stops (None: none)."""

    def __init__(
        self,
        robot: ArmKinematics,
        shoulder: ShoulderFrame,
        field: SafetyField,
        probe: StrainProbe,
        impedance: ImpedanceLaw,
        guard: CommandGuard,
        mode: ExerciseMode,
        dt: float,
        arm_gravity: ArmGravity | None = None,
        offset_rate_deg_s: float = 60.0,
        offset_accel_deg_s2: float = 1200.0,
        offset_time_constant_s: float = 0.05,
        stiffness_ramp_s: float = 0.1,
        twist_filter_s: float = 0.02,
        swap_s: float = 1.0,
        null_space: NullSpaceController | None = None,
        joint_stops: JointStops | None = None,
    ) -> None:
        self.robot = robot
        self.shoulder = shoulder
        self.field = field
        self.probe = probe
        self.impedance = impedance
        self.guard = guard
        self.mode = mode.checked()
        self.dt = float(dt)
        self.arm_gravity = arm_gravity
        self.null_space = null_space
        self.joint_stops = joint_stops
        self.offset_rate = float(offset_rate_deg_s)
        self.offset_dv = float(offset_accel_deg_s2) * self.dt  # deg/s per tick
        self.offset_tau = max(float(offset_time_constant_s), self.dt)
        self._offset_v = np.zeros(3)  # deg/s
        self.swap_s = float(swap_s)
        self._old_field: SafetyField | None = None  # the field being faded out after a swap
        self._swap_elapsed_s = 0.0
        self.blend_step = self.dt / stiffness_ramp_s if stiffness_ramp_s > 0 else 1.0
        self._blend = 0.0  # 0: low stiffness, 1: high; moves by blend_step per tick
        self._twist_rel = np.zeros(6)  # low-passed reference twist relative to the arm, [m/s; rad/s]
        self._twist_gain = self.dt / (twist_filter_s + self.dt)
        self._offset = np.zeros(3)
        self._pe_hint: float | None = None
        self._previous_ref: tuple[np.ndarray, np.ndarray] | None = None

    def _smooth_offset(self, offset_raw: np.ndarray) -> None:
        """Move the guiding offset toward offset_raw (deg): first order with speed and acceleration limits, and
        exactly onto it when within 1e-6 deg and nearly at rest (so a safe pose has exactly zero offset)."""
        error = offset_raw - self._offset
        v_wanted = np.minimum(np.maximum(error / self.offset_tau, -self.offset_rate), self.offset_rate)
        self._offset_v += np.minimum(np.maximum(v_wanted - self._offset_v, -self.offset_dv), self.offset_dv)
        self._offset += self._offset_v * self.dt
        if (np.abs(offset_raw - self._offset) < 1e-6).all() and (np.abs(self._offset_v) < 1e-3).all():
            self._offset[:] = offset_raw
            self._offset_v[:] = 0.0

    def shoulder_torques(self, result: TickResult) -> np.ndarray:
        """(3,) Nm: a tick's impedance wrench as shoulder torques [AR, PE, SE] (thesis B.3, virtual-work form).
        For display and analysis: computed by the log writer and the telemetry, off the command's path."""
        return self.shoulder.shoulder_torques(result.alpha, result.wrench.F_base, result.wrench.M_base)

    def strain(self, result: TickResult) -> np.ndarray:
        """(n_tendons,) % at a tick's actual pose; like shoulder_torques, off the command's path."""
        return self.probe.at(result.alpha)

    def swap_field(self, field: SafetyField) -> None:
        """Use a new safety field (new threshold or zones) from the next tick on, fading its reference in over
        swap_s (1 s): the reference is the blend of the old field's and the new one's, so a threshold change
        while the patient is guided moves the guiding torque gradually (the safe state and the unsafe flag
        follow both fields until the fade ends)."""
        self._old_field = self.field if self.swap_s > 0 else None
        self._swap_elapsed_s = 0.0
        self.field = field
        field.reset()

    def reset(self) -> None:
        """Start afresh (a new session or after a pause): no offset, no memory, zero previous command."""
        self._offset[:] = 0.0
        self._offset_v[:] = 0.0
        self._twist_rel[:] = 0.0
        self._blend = 0.0
        self._pe_hint = None
        self._previous_ref = None
        self.field.reset()
        self._old_field = None
        self.guard.reset()
        if self.null_space is not None:
            self.null_space.reset()
        if self.joint_stops is not None:
            self.joint_stops.reset()

    def tick(self, q: np.ndarray, dq: np.ndarray) -> TickResult:
        R_act, p_act = self.robot.arm_pose(q)
        J = self.robot.arm_jacobian(q)  # (6, 7) [v; w] in the base frame
        twist_act = J @ dq  # (6,)
        alpha = self.shoulder.angles(R_act, pe_hint_deg=self._pe_hint)
        self._pe_hint = float(alpha[1])
        safety_input = self.mode.safety_input(alpha)
        safety = self.field.reference(safety_input)
        if self._old_field is not None:
            self._swap_elapsed_s += self.dt
            w = min(1.0, self._swap_elapsed_s / self.swap_s)
            old = self._old_field.reference(safety_input)
            safety = safety._replace(
                alpha=(1.0 - w) * old.alpha + w * safety.alpha,
                unsafe=safety.unsafe or old.unsafe,
                outside_rom=safety.outside_rom or old.outside_rom,
            )
            if w >= 1.0:
                self._old_field = None
        self._smooth_offset(safety.alpha - alpha if self.mode.guides else np.zeros(3))  # transparent: no guidance
        alpha_ref = alpha + self._offset
        if not self._offset.any():
            # no guiding offset: the reference is the actual pose and twist, and the wrench is exactly zero
            R_ref, p_ref, twist_ref = R_act, p_act, twist_act
            self._twist_rel[:] = 0.0
        else:
            # move the actual pose by the shoulder rotation from alpha to alpha_ref: only the shoulder's
            # rotations are guided, never the (small) distance of the brace from the ideal arm sphere
            R_delta = self.shoulder.ee_pose(alpha_ref)[0] @ self.shoulder.ee_pose(alpha)[0].T
            p_sh = self.shoulder.p_base_shoulder
            R_ref, p_ref = R_delta @ R_act, p_sh + R_delta @ (p_act - p_sh)
            if self._previous_ref is not None:
                R_prev, p_prev = self._previous_ref
                fd = np.concatenate(((p_ref - p_prev) / self.dt, log_so3(R_ref @ R_prev.T) / self.dt))
                # low-pass the reference's velocity relative to the arm: the finite difference of the reference
                # carries the tick-to-tick jitter of the measured pose, which D (about 40 N s/m) would pass on
                self._twist_rel += (fd - twist_act - self._twist_rel) * self._twist_gain
            twist_ref = twist_act + self._twist_rel
        self._previous_ref = (R_ref, p_ref)
        target = 1.0 if safety.unsafe else 0.0
        self._blend = min(max(target, self._blend - self.blend_step), self._blend + self.blend_step)
        wrench = self.impedance.wrench(
            R_ref, p_ref, twist_ref, R_act, p_act, twist_act, high=safety.unsafe, blend=self._blend
        )
        if self.arm_gravity is not None:
            F_g, M_g = self.arm_gravity(R_act, p_act)
        else:
            F_g, M_g = np.zeros(3), np.zeros(3)
        F = np.concatenate((wrench.F_base + F_g, wrench.M_base + M_g))
        if self.null_space is not None:
            ns = self.null_space(q, dq, J)
            tau_null, tau_friction = ns.tau, ns.tau_friction
        else:
            tau_null, tau_friction = np.zeros(7), np.zeros(7)
        tau_stops = self.joint_stops(q, dq) if self.joint_stops is not None else np.zeros(7)
        command = self.guard(J.T @ F + tau_null + tau_friction + tau_stops)
        return TickResult(
            tau_cmd=command.tau,
            alpha=alpha,
            alpha_ref=alpha_ref,
            alpha_ref_raw=safety.alpha,
            safety=safety,
            R_act=R_act,
            p_act=p_act,
            R_ref=R_ref,
            p_ref=p_ref,
            wrench=wrench,
            F_g=np.asarray(F_g, dtype=float),
            M_g=np.asarray(M_g, dtype=float),
            saturated=wrench.saturated or command.saturated,
            rate_limited=command.rate_limited,
            tau_null=tau_null,
            tau_friction=tau_friction,
            tau_stops=tau_stops,
        )
