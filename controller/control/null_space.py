"""Null-space control of the 7-joint arm under the 6-D task: posture, damping, joint-limit and singularity
avoidance, with torques that do no work in task space.

The task (the arm frame's pose, 6-D) leaves one joint-space direction free: the self-motion of the iiwa's
elbow about the shoulder-wrist line. Nothing held it before, and the patient's moves drove it (joint 3 at twice
its rated speed with joint 5 at its limit in the `explore` scenario). Every tick:

    tau_0  = K (q_p - q) - D dq + tau_limits(q) + tau_align(q) + tau_manip(q)        joint space, Nm
    tau_ns = N^T tau_0,   N^T = I - J^T Lambda J M^-1,   Lambda = (J M^-1 J^T)^-1

- posture q_p: configured, or the joint configuration at the first tick after reset() (the session's start);
- tau_limits: a spring from `limit_margin_deg` before each position limit, growing towards the limit
  (limit_stiffness (margin - distance), pushing away), zero elsewhere;
- tau_align: the same spring within `alignment_margin_deg` of q2 = 0 and q6 = 0, where joints 1 and 3 (5 and 7)
  align and the task needs them to turn fast against each other (the `explore` failure), pushing to the side
  the joint is on (its sign ramped in over +-3 deg about 0, so that the torque is continuous);
- tau_manip: the gradient of the potential 1/2 k (ln(w_0 / w))^2 while the manipulability
  w = sqrt(det(J J^T)) is below w_0 (zero above): it steers the self-motion away from singular configurations
  (where J loses rank: the arm stretched, or joints 2 and 6 both at 0). The gradient of ln w is exact
  (log_manipulability_gradient);
- the projector is Khatib's dynamically consistent one: J M^-1 N^T = 0, so tau_ns gives the arm frame no
  acceleration and the patient in the brace feels none of it. The static projector I - J^T (J^+)^T only rules out
  a force at rest: its torque still accelerates the arm frame through the robot's inertia, felt as a push
  whenever the posture or the damping acts. Cost: M^-1 (Pinocchio, about 3 us) and one 6x6 eigendecomposition
  (LAPACK's dsyev, about 3 us), shared with tau_friction;
- near a task singularity Lambda is inverted with damping: the eigenvalues mu of J M^-1 J^T (inverse effective
  masses, 1/kg and 1/(kg m^2)) become mu / (mu^2 + lambda^2), lambda^2 = lambda_max^2 (1 - (mu_min / eps)^2)
  when mu_min < eps and 0 otherwise, so the projector is exact away from singularities and bounded at them;
- tau_ns is scaled as a whole (direction kept, so still no work in task space) to at most torque_max_nm on any
  joint; the command guard's limits then apply to the sum of task and null-space torques as before;
- tau_friction = J^T Lambda J M^-1 tau_f(dq_n), tau_f(v) = b v + f tanh(v / v_0) per joint, dq_n = N dq =
  dq - M^-1 J^T Lambda J dq the self-motion part of dq: the task-space torque that cancels the arm frame's
  acceleration by the joints' friction as the elbow turns (-J M^-1 tau_f). Without it the self-motion unsticks
  the joints, and the friction's reaction, not the velocity products (J-dot dq, C dq: compensating them changed
  nothing, measured), pushed the stand-in's passive arm by 12 mm in 1 s. b, f: the robot's joint friction as the
  control law sees it (default: the stand-in's, controller.robot.description.JOINT_DAMPING and JOINT_FRICTION);
  capped at friction_torque_max_nm on any joint. Unlike tau_ns it does act in task space, by design: it removes
  a force the self-motion would put on the patient;
- after reset() (a session's start) tau_ns is zero for START_DELAY_S, while the guard's rate limit ramps the arm's
  weight in, and then ramps in over start_ramp_s: the guard clips joints one by one, which would turn a
  null-space torque arriving at once into a push on the arm. tau_friction acts from the first tick: it is as
  continuous as dq, and delayed it would leave the self-motion of the ramp uncompensated (2.7 mm of drift).

On by default (NullSpaceConfig.enabled); docs/control.md, "The arm's null space", has the measurements.

A non-finite value raises NullSpaceError (a ControllerError: the control process enters its safe state).
"""

from __future__ import annotations

import math
from typing import Annotated, NamedTuple, Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from scipy.linalg import lapack

from controller.errors import ControllerError
from controller.robot.description import JOINT_DAMPING, JOINT_FRICTION, N_JOINTS, Q_LOWER, Q_UPPER

Finite = Annotated[float, Field(allow_inf_nan=False)]
JointVector = tuple[Finite, Finite, Finite, Finite, Finite, Finite, Finite]


class NullSpaceError(ControllerError, ValueError):
    """A null-space input or result is not finite, or its shapes do not match."""


class NullSpaceConfig(BaseModel):
    """The null-space law's parameters (SessionConfig.null_space). Joint-space gains apply to every joint."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = True  # False: no null-space torque at all, tau_ns nor tau_friction (the law before issue 11)
    posture_deg: JointVector | None = None  # (7,) deg within the joint limits; None: the session's start
    stiffness_nm_rad: Annotated[float, Field(ge=0, le=100)] = 3.0  # posture
    damping_nm_s_rad: Annotated[float, Field(ge=0, le=50)] = 15.0  # a null-space speed of at most torque_max / D
    limit_margin_deg: Annotated[float, Field(gt=0, le=45)] = 15.0  # band before each limit where the spring acts
    limit_stiffness_nm_rad: Annotated[float, Field(ge=0, le=500)] = 40.0
    alignment_margin_deg: Annotated[float, Field(gt=0, le=60)] = 25.0  # band about q2 = 0 and q6 = 0
    alignment_stiffness_nm_rad: Annotated[float, Field(ge=0, le=500)] = 30.0
    manipulability_min: Annotated[float, Field(gt=0, le=1)] = 0.02  # w_0 (mixed units: m^3 rad^3 per ...)
    manipulability_gain_nm: Annotated[float, Field(ge=0, le=50)] = 2.0  # k
    mobility_min: Annotated[float, Field(gt=0, le=10)] = 0.002  # eps: smallest eigenvalue of J M^-1 J^T undamped
    damping_max: Annotated[float, Field(gt=0, le=10)] = 0.002  # lambda_max, same units as the eigenvalues
    torque_max_nm: Annotated[float, Field(gt=0, le=40)] = 5.0  # largest null-space torque on any joint
    start_ramp_s: Annotated[float, Field(ge=0, le=10)] = 1.0  # after START_DELAY_S, from zero to full
    # the joints' friction whose reaction to the self-motion is cancelled (tau_friction; 0 and 0: none)
    friction_viscous_nm_s_rad: Annotated[float, Field(ge=0, le=20)] = JOINT_DAMPING  # b
    friction_coulomb_nm: Annotated[float, Field(ge=0, le=20)] = JOINT_FRICTION  # f
    friction_speed_rad_s: Annotated[float, Field(gt=0, le=1)] = 0.01  # v_0: tanh(v / v_0) for sign(v)
    friction_torque_max_nm: Annotated[float, Field(gt=0, le=10)] = 2.0  # largest tau_friction on any joint

    @model_validator(mode="after")
    def _posture_within_limits(self) -> NullSpaceConfig:
        if self.posture_deg is not None:
            q = np.radians(self.posture_deg)
            bad = np.flatnonzero((q <= Q_LOWER) | (q >= Q_UPPER))
            if bad.size:
                i = int(bad[0])
                raise ValueError(
                    f"posture_deg[{i}] = {self.posture_deg[i]} deg is outside the limits of joint A{i + 1}: "
                    f"({math.degrees(Q_LOWER[i]):.0f}, {math.degrees(Q_UPPER[i]):.0f}) deg"
                )
        return self


START_DELAY_S = 0.2  # s after reset() with no null-space torque (the guard ramps the arm's weight in over ~0.1 s)


class JointDynamics(Protocol):
    """What the null-space law needs of the robot model: M(q)^-1."""

    def mass_inverse(self, q: np.ndarray) -> np.ndarray: ...


class NullSpaceTorque(NamedTuple):
    """One tick: tau (7,) Nm, the projected and capped null-space torque (no work in task space);
    tau_friction (7,) Nm, the cancellation of the friction's reaction to the self-motion (module docstring);
    manipulability w = sqrt(det(J J^T)); limit_distance_rad: the smallest distance of any joint to its position
    limit; scaled: tau capped this tick. The law commands tau + tau_friction."""

    tau: np.ndarray
    manipulability: float
    limit_distance_rad: float
    scaled: bool
    tau_friction: np.ndarray


_ROLL_1, _ROLL_2 = [1, 2, 0], [2, 0, 1]


def _cross_columns(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise cross products of (3, m) arrays (np.cross on rows costs several times more for 7 to 21)."""
    return a[_ROLL_1] * b[_ROLL_2] - a[_ROLL_2] * b[_ROLL_1]


def log_manipulability_gradient(J: np.ndarray, regularisation: float = 1e-9) -> tuple[float, np.ndarray]:
    """(w, d ln w / dq (n,) 1/rad) for w = sqrt(det(J J^T)), J (6, n) the geometric Jacobian [v; w] of a point
    on the last link of a chain of revolute joints, in a world-aligned frame (Pinocchio's LOCAL_WORLD_ALIGNED).

    d ln w / dq_i = <dJ/dq_i, P>, P = (J J^T)^-1 J, and the columns' derivatives follow from J alone: for
    i <= j, dv_j/dq_i = w_i x v_j and dw_j/dq_i = w_i x w_j; for i > j, dv_j/dq_i = w_j x v_i, dw_j/dq_i = 0.
    So grad_i = w_i . sum_{j >= i} (v_j x Pv_j + w_j x Pw_j) + v_i . sum_{j < i} (Pv_j x w_j), O(n).
    `regularisation` is added to J J^T's diagonal before it is inverted (a bounded gradient at a singularity).
    """
    n = J.shape[1]
    JJt = J @ J.T
    w = math.sqrt(max(float(np.linalg.det(JJt)), 0.0))
    P = np.linalg.solve(JJt + regularisation * np.eye(6), J)  # (6, n)
    v, z = J[:3], J[3:]  # (3, n) each
    c = _cross_columns(np.concatenate((v, z, P[:3]), axis=1), np.concatenate((P[:3], P[3:], z), axis=1))
    a, b = c[:, :n] + c[:, n : 2 * n], c[:, 2 * n :]  # (3, n): v_j x Pv_j + w_j x Pw_j, Pv_j x w_j
    suffix = np.cumsum(a[:, ::-1], axis=1)[:, ::-1]  # sum_{j >= i} a_j
    prefix = np.cumsum(b, axis=1) - b  # sum_{j < i} b_j
    return w, (z * suffix).sum(axis=0) + (v * prefix).sum(axis=0)


def joint_limit_torque(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, margin: float, k: float) -> np.ndarray:
    """(n,) Nm: k (margin - d) away from a limit at distance d < margin (rad), zero farther than margin."""
    return k * (np.maximum(margin - (q - lower), 0.0) - np.maximum(margin - (upper - q), 0.0))


ALIGNING_JOINTS = (1, 5)  # A2 and A6 (0-based): at 0, A1 and A3 (A5 and A7) share an axis
_ALIGN_RAMP_RAD = math.radians(3.0)


def alignment_torque(q: np.ndarray, margin: float, k: float) -> np.ndarray:
    """(n,) Nm: k (margin - |q_i|) away from q_i = 0 for the aligning joints within margin (rad) of 0, its sign
    that of q_i (ramped linearly over +-3 deg about 0, so continuous), zero elsewhere."""
    tau = np.zeros(q.shape[0])
    for i in ALIGNING_JOINTS:
        x = float(q[i])
        if abs(x) < margin:
            tau[i] = k * (margin - abs(x)) * min(max(x / _ALIGN_RAMP_RAD, -1.0), 1.0)
    return tau


def _symmetric_eigen(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(eigenvalues ascending, eigenvectors as columns) of the symmetric A, by LAPACK's dsyev through SciPy:
    the same routine family as np.linalg.eigh, at under half its cost for a 6x6 (2.8 against 6.8 us measured),
    which matters every tick of a 1 kHz loop."""
    mu, U, info = lapack.dsyev(A)
    if info != 0:
        raise NullSpaceError(f"the eigendecomposition of J M^-1 J^T failed (LAPACK dsyev info {info})")
    return mu, U


def task_inertia(JMinv: np.ndarray, J: np.ndarray, mobility_min: float, damping_max: float) -> np.ndarray:
    """(6, 6) Lambda, the damped inverse of J M^-1 J^T (module docstring) from JMinv = J M^-1 (6, n) and J (6, n):
    the exact inverse while every eigenvalue of J M^-1 J^T is >= mobility_min."""
    mu, U = _symmetric_eigen(JMinv @ J.T)  # ascending
    mu_min = float(mu[0])
    lam2 = damping_max**2 * (1.0 - (mu_min / mobility_min) ** 2) if mu_min < mobility_min else 0.0
    inv_mu = mu / (mu * mu + lam2) if lam2 > 0.0 else 1.0 / mu
    return (U * inv_mu) @ U.T


def dynamically_consistent_projection(
    tau0: np.ndarray, J: np.ndarray, Minv: np.ndarray, mobility_min: float, damping_max: float
) -> np.ndarray:
    """N^T tau0 = tau0 - J^T Lambda J M^-1 tau0 (n,), Lambda the damped inverse of J M^-1 J^T (module
    docstring). Exact (J M^-1 N^T tau0 = 0 to rounding) while every eigenvalue of J M^-1 J^T is >= mobility_min."""
    JMinv = J @ Minv  # (6, n)
    return _project(tau0, J, JMinv, task_inertia(JMinv, J, mobility_min, damping_max))


def _project(tau0: np.ndarray, J: np.ndarray, JMinv: np.ndarray, Lam: np.ndarray) -> np.ndarray:
    """N^T tau0 from J, J M^-1 and Lambda (dynamically_consistent_projection with them computed once a tick)."""
    return tau0 - J.T @ (Lam @ (JMinv @ tau0))


def friction_reaction_torque(
    dq: np.ndarray, J: np.ndarray, Minv: np.ndarray, config: NullSpaceConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(tau_friction (n,) Nm, dq_n (n,) rad/s): J^T Lambda J M^-1 tau_f(dq_n), the torque whose task-space
    acceleration cancels that of the joints' friction -tau_f(dq_n) against the self-motion dq_n = N dq
    (module docstring), and dq_n. Not capped (the controller caps it)."""
    JMinv = J @ Minv  # (6, n)
    return _friction_reaction(dq, J, JMinv, task_inertia(JMinv, J, config.mobility_min, config.damping_max), config)


def _friction_reaction(
    dq: np.ndarray, J: np.ndarray, JMinv: np.ndarray, Lam: np.ndarray, config: NullSpaceConfig
) -> tuple[np.ndarray, np.ndarray]:
    """friction_reaction_torque from J, J M^-1 and Lambda computed once a tick."""
    c = config
    dq_n = dq - JMinv.T @ (Lam @ (J @ dq))  # M^-1 J^T Lambda J dq, Minv symmetric
    tau_f = c.friction_viscous_nm_s_rad * dq_n + c.friction_coulomb_nm * np.tanh(dq_n / c.friction_speed_rad_s)
    return J.T @ (Lam @ (JMinv @ tau_f)), dq_n


def _manipulability(J: np.ndarray) -> float:
    """w = sqrt(det(J J^T)) from the Cholesky factor of J J^T (LAPACK's dpotrf: 0.5 against np.linalg.det's
    3.5 us); 0 where J J^T is not positive definite (J has lost rank: w is 0 there, or below rounding)."""
    L, info = lapack.dpotrf(J @ J.T)
    if info != 0:
        return 0.0
    return float(L.diagonal().prod())


class NullSpaceController:
    """The null-space torque of each tick (module docstring). dynamics: M(q)^-1; config: NullSpaceConfig;
    dt: the control period (s), for the start ramp."""

    def __init__(self, dynamics: JointDynamics, config: NullSpaceConfig | None = None, dt: float = 0.002) -> None:
        self.dynamics = dynamics
        self.dt = float(dt)
        self._elapsed_s = 0.0
        self.config = c = config or NullSpaceConfig()
        self.margin = math.radians(c.limit_margin_deg)
        self.alignment_margin = math.radians(c.alignment_margin_deg)
        self._configured = None if c.posture_deg is None else np.radians(np.array(c.posture_deg, dtype=float))
        self._posture: np.ndarray | None = self._configured
        self._cancels_friction = c.friction_viscous_nm_s_rad > 0.0 or c.friction_coulomb_nm > 0.0

    @property
    def posture(self) -> np.ndarray | None:
        """(7,) rad: the posture held in the null space (None until the first tick when not configured)."""
        return None if self._posture is None else self._posture.copy()

    def reset(self) -> None:
        """A new session: the posture is the configured one, or the next tick's joint configuration."""
        self._posture = self._configured
        self._elapsed_s = 0.0

    def __call__(self, q: np.ndarray, dq: np.ndarray, J: np.ndarray) -> NullSpaceTorque:
        """The null-space torque at joint positions q (7,) rad, velocities dq (7,) rad/s, task Jacobian J (6, 7)."""
        c = self.config
        if q.shape != (N_JOINTS,) or dq.shape != (N_JOINTS,) or J.shape != (6, N_JOINTS):
            raise NullSpaceError(
                f"q, dq must be ({N_JOINTS},) and J (6, {N_JOINTS}), got {q.shape}, {dq.shape}, {J.shape}"
            )
        if self._posture is None:
            self._posture = q.copy()
        tau0 = c.stiffness_nm_rad * (self._posture - q) - c.damping_nm_s_rad * dq
        tau0 += joint_limit_torque(q, Q_LOWER, Q_UPPER, self.margin, c.limit_stiffness_nm_rad)
        tau0 += alignment_torque(q, self.alignment_margin, c.alignment_stiffness_nm_rad)
        w = _manipulability(J)
        if w < c.manipulability_min:  # the gradient (about 30 us) only where the potential acts
            w, grad_ln_w = log_manipulability_gradient(J)
            tau0 += c.manipulability_gain_nm * math.log(c.manipulability_min / max(w, 1e-12)) * grad_ln_w
        JMinv = J @ self.dynamics.mass_inverse(q)  # M^-1, J M^-1 and Lambda once a tick, for both torques
        Lam = task_inertia(JMinv, J, c.mobility_min, c.damping_max)
        tau = _project(tau0, J, JMinv, Lam)
        if self._cancels_friction:
            tau_friction = _friction_reaction(dq, J, JMinv, Lam, c)[0]
        else:  # no friction configured (towards a real robot, by default): the term is zero, skip its cost
            tau_friction = np.zeros(N_JOINTS)
        peak, peak_friction = float(np.abs(tau).max()), float(np.abs(tau_friction).max())
        if not (math.isfinite(peak) and math.isfinite(peak_friction)):
            raise NullSpaceError(f"null-space torque not finite at q = {q.tolist()} rad")
        if peak_friction > c.friction_torque_max_nm:
            tau_friction *= c.friction_torque_max_nm / peak_friction
        ramp = self._elapsed_s - START_DELAY_S
        gain = (1.0 if ramp >= c.start_ramp_s else max(ramp, 0.0) / c.start_ramp_s) if c.start_ramp_s > 0 else 1.0
        self._elapsed_s += self.dt
        scaled = peak > c.torque_max_nm
        if scaled:
            tau *= c.torque_max_nm / peak
        if gain < 1.0:
            tau *= gain
        distance = float(min((q - Q_LOWER).min(), (Q_UPPER - q).min()))
        return NullSpaceTorque(tau, w, distance, scaled, tau_friction)
