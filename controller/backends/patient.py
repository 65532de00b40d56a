"""The simulated patient's intention torque: the pull toward a target pose (the arm's segments and gravity wrench
are in controller.arm, shared with the control law).

Angles alpha = [AR, PE, SE] in degrees at the interface, torques [tau_AR, tau_PE, tau_SE] in Nm.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controller.errors import BackendError


class Intention(NamedTuple):
    """The patient's pull toward a target pose: tau = kp (alpha_t - alpha) - kd dalpha (rad units),
    scaled down to |tau| <= tau_max (Euclidean norm, keeping the direction).

    kp Nm/rad, kd Nm s/rad, tau_max Nm. Defaults: 15 Nm reaches saturation at 43 degrees of error; a
    voluntary but gentle effort (maximal shoulder torques are several times higher).
    """

    kp: float = 20.0
    kd: float = 2.0
    tau_max: float = 15.0

    def torque(self, alpha_deg: np.ndarray, dalpha_deg_s: np.ndarray, target_deg: np.ndarray) -> np.ndarray:
        """[tau_AR, tau_PE, tau_SE] (3,) Nm for alpha, dalpha (deg, deg/s) and the target (deg), all [AR, PE, SE]."""
        err = np.radians(np.asarray(target_deg, dtype=float) - np.asarray(alpha_deg, dtype=float))
        tau = self.kp * err - self.kd * np.radians(np.asarray(dalpha_deg_s, dtype=float))
        norm = float(np.linalg.norm(tau))
        if not math.isfinite(norm):
            raise BackendError(f"patient torque is not finite (alpha {alpha_deg!r}, target {target_deg!r})")
        return tau * (self.tau_max / norm) if norm > self.tau_max else tau


PASSIVE = Intention(0.0, 0.0, 0.0)
