"""Soft end stops before the robot's joint limits: a spring and a damper in the last few degrees of each
joint's range, which the patient feels as the end of the robot's reach.

Why. A real iiwa stops at its software limit switches (a robot-side stop: the FRI session leaves
COMMANDING_ACTIVE and the control process enters its safe state, docs/robot.md), with the patient's arm held
in the brace; the MuJoCo stand-in only stops the joint softly. On the demo placement the simulated patient drove
a wrist joint (A5 or A7) past its limit in most sessions: `explore` seed 1 within 1.7 s, and for 46 % of its
120 s; exp1 (the thesis's experiment 1) for 42 % of its ticks, exp3 for 4 % (docs/control.md, "Soft end
stops"). The null-space law cannot help there: it only turns the elbow, and the brace's orientation, which the
patient sets, sets the wrist. So the arm itself is held back, before the robot stops it:

    d_j   = distance of joint j to its nearer limit (rad); s_j = +1 near the lower limit, -1 near the upper
    u_j   = max(0, 1 - d_j / margin)                     (0 outside the band, 1 at the limit)
    tau_j = clip(g (s_j k margin u_j - b u_j dq_j), -cap_j, cap_j)          (Nm)

k margin u_j is a spring that starts at zero at the band's edge and pushes away from the limit; the damper,
faded in with the same u_j so that tau is continuous in q and dq, acts both ways: the joint leaves the band
slowly, never flung out of it. That matters at the wrist: with A6 near 0, A5 and A7 turning against each other
leave the arm frame where it is, and only the wrist's small inertia resists a torque along that motion (an
undamped stop, 1.7 deg from A5's limit at exp1's start, spun A5 and A7 to twice their rated speed in 22 ms, in
the stand-in). cap_j is `torque_fraction` of the joint's rated torque, below the command guard's saturation (0.5
of rated), so a task torque on top still has room. g ramps from 0 to 1 over `start_ramp_s` from construction (a
session's start) or reset(), so that a start configuration inside a band does not meet the stop at once.
Unlike the null-space torque it is not projected: it acts in task space on purpose (the patient's arm is pushed
back from where the robot cannot follow), as an anatomical end of range would. Where an end stop and a strain
zone's guidance disagree, the arm settles between them; a patient who pushes through the stop reaches the
robot's own limit and its stop, as before.

Zero torque whenever every joint is farther than `margin_deg` from its limits. A non-finite input raises
JointStopError (a ControllerError: the control process enters its safe state).
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from controller.errors import ControllerError


class JointStopError(ControllerError, ValueError):
    """A joint-stop input is not finite, or its shape does not match the robot's joints."""


class JointStopsConfig(BaseModel):
    """The soft end stops' parameters (SessionConfig.joint_stops); the same for every joint."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = True
    margin_deg: Annotated[float, Field(gt=0, le=20)] = 6.0  # the band before each limit where the stop acts
    stiffness_nm_rad: Annotated[float, Field(ge=0, le=2000)] = 400.0
    damping_nm_s_rad: Annotated[float, Field(ge=0, le=500)] = 60.0  # at the limit; faded in over the band
    torque_fraction: Annotated[float, Field(gt=0, le=0.5)] = 0.4  # cap, of each joint's rated torque
    start_ramp_s: Annotated[float, Field(ge=0, le=10)] = 1.0  # the stops fade in after reset()


class JointStops:
    """tau(q, dq) (7,) Nm: the soft end stops for joints with limits lower, upper (rad) and rated torques
    tau_rated (Nm), called once per control period dt (s)."""

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        tau_rated: np.ndarray,
        config: JointStopsConfig | None = None,
        dt: float = 0.002,
    ) -> None:
        self.config = config or JointStopsConfig()
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
        self.cap = self.config.torque_fraction * np.array(tau_rated, dtype=float)
        n = self.lower.shape
        if self.upper.shape != n or self.cap.shape != n or len(n) != 1:
            raise JointStopError("lower, upper and tau_rated must be vectors of one length")
        if not (
            np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper)) and np.all(self.upper > self.lower)
        ):
            raise JointStopError("joint limits must be finite with upper > lower")
        if not (np.all(np.isfinite(self.cap)) and np.all(self.cap > 0)):
            raise JointStopError("rated torques must be finite and positive")
        self.margin = math.radians(self.config.margin_deg)
        # never wider than half a joint's range: the two bands of a joint do not overlap
        self.margin = min(self.margin, float(np.min(self.upper - self.lower)) / 2)
        self._spring = self.config.stiffness_nm_rad * self.margin
        self._damping = self.config.damping_nm_s_rad
        if not (math.isfinite(dt) and dt > 0):
            raise JointStopError(f"dt must be a positive number of seconds, got {dt}")
        self._gain_step = dt / self.config.start_ramp_s if self.config.start_ramp_s > 0 else 1.0
        self._gain = 0.0

    def reset(self) -> None:
        """Fade the stops in afresh over start_ramp_s, as at construction (SafetyController.reset)."""
        self._gain = 0.0

    def __call__(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        if q.shape != self.lower.shape or dq.shape != self.lower.shape:
            raise JointStopError(f"q and dq must have shape {self.lower.shape}, got {q.shape} and {dq.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise JointStopError("joint positions and speeds must be finite")
        self._gain = min(1.0, self._gain + self._gain_step)
        to_lower = q - self.lower
        to_upper = self.upper - q
        sign = np.where(to_lower <= to_upper, 1.0, -1.0)  # the push away from the nearer limit
        depth = np.clip(1.0 - np.minimum(to_lower, to_upper) / self.margin, 0.0, 1.0)
        if not depth.any():
            return np.zeros_like(q)
        tau = self._gain * depth * (sign * self._spring - self._damping * dq)
        return np.clip(tau, -self.cap, self.cap)
