"""JointVelocityEstimate: joint velocities from measured positions (FRI carries none), filtered.

Each update differentiates the measured positions over the time since the previous message (the robot's clock,
so a lost message lengthens the step instead of doubling the speed) and low-passes the result with a first-order
filter of cutoff `cutoff_hz` (exact discretisation: y += (1 - exp(-2 pi f dt)) (x - y)). The default cutoff, 40 Hz,
leaves the impedance law's damping a phase lag of 7 deg at 5 Hz, well above the arm's guided motion (~1 Hz), and
divides the quantisation noise of a 1-2 ms difference by about 3 to 6.
"""

from __future__ import annotations

import math

import numpy as np

from controller.errors import BackendError


class JointVelocityEstimate:
    """Filtered joint velocities (n,) rad/s from positions (n,) rad at times t (s). cutoff_hz > 0."""

    def __init__(self, cutoff_hz: float = 40.0, n: int = 7) -> None:
        if not (math.isfinite(cutoff_hz) and cutoff_hz > 0.0):
            raise BackendError(f"cutoff_hz must be a positive number of Hz, got {cutoff_hz!r}")
        self.cutoff_hz = float(cutoff_hz)
        self._q: np.ndarray | None = None  # (n,) rad, the previous positions
        self._t = 0.0
        self._dq = np.zeros(n)  # (n,) rad/s

    @property
    def dq(self) -> np.ndarray:
        """(n,) rad/s: the current estimate (a copy); zero before the second update."""
        return self._dq.copy()

    def update(self, t_s: float, q_rad: np.ndarray) -> np.ndarray:
        """Take positions q_rad (n,) measured at t_s; returns the new estimate (n,) rad/s. A time that does not
        advance (a repeated or reordered timestamp) keeps the estimate and the previous positions."""
        q = np.asarray(q_rad, dtype=float)
        if self._q is None:
            self._q, self._t = q.copy(), float(t_s)
            return self.dq
        step_s = float(t_s) - self._t
        if not step_s > 0.0:
            return self.dq
        raw = (q - self._q) / step_s
        self._dq += (1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * step_s)) * (raw - self._dq)
        self._q, self._t = q.copy(), float(t_s)
        return self.dq
