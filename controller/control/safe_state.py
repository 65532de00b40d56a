"""The safe state's hold and the deadline monitor of the session loop (controller.control.loop).

Hold: the robot holds the arm pose of the moment of entry with the high stiffness and its damping (twist reference
zero), plus the arm-gravity compensation and the soft end stops (controller.control.joint_stops), through the same
command guard as the control law (so the command does not jump). Used for the safe state, for pause, and at the end
of a session.

DeadlineMonitor: in real time, a tick is late when it starts more than half a period after its schedule; the
budget is exceeded after more than `max_consecutive` late ticks in a row, or more than `max_fraction` of the
last second's ticks late.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from controller.control.law import SafetyController


class Hold:
    """Hold a captured arm pose with high stiffness and damping (the safe state, pause, end of session)."""

    def __init__(self, controller: SafetyController) -> None:
        self.c = controller
        self.impedance = controller.impedance
        self.pose: tuple[np.ndarray, np.ndarray] | None = None

    def capture(self, q: np.ndarray) -> None:
        self.pose = self.c.robot.arm_pose(q)

    def tick(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        R_act, p_act = self.c.robot.arm_pose(q)
        J = self.c.robot.arm_jacobian(q)
        if self.pose is None:
            self.pose = (R_act, p_act)
        R_hold, p_hold = self.pose
        w = self.impedance.wrench(R_hold, p_hold, np.zeros(6), R_act, p_act, J @ dq, high=True)
        F_g, M_g = np.zeros(3), np.zeros(3)
        if self.c.arm_gravity is not None:
            F_g, M_g = self.c.arm_gravity(R_act, p_act)
        tau = J.T @ np.concatenate((w.F_base + F_g, w.M_base + M_g))
        if self.c.joint_stops is not None:  # the soft end stops hold in a pause too (minutes, the patient pushing)
            tau = tau + self.c.joint_stops(q, dq)
        return self.c.guard(tau).tau


class DeadlineMonitor:
    """Counts late ticks (a tick starting more than half a period after its schedule)."""

    def __init__(self, dt: float, max_consecutive: int, max_fraction: float) -> None:
        self.dt = dt
        self.max_consecutive = max_consecutive
        self.max_fraction = max_fraction
        self.window: deque[bool] = deque(maxlen=max(1, round(1.0 / dt)))
        self.misses = 0
        self.consecutive = 0

    def record(self, late_s: float) -> str | None:
        """Record one tick's lateness; returns the reason when the budget is exceeded."""
        missed = late_s > 0.5 * self.dt
        self.window.append(missed)
        self.misses += missed
        self.consecutive = self.consecutive + 1 if missed else 0
        if self.consecutive > self.max_consecutive:
            return f"deadline: {self.consecutive} consecutive ticks late"
        if len(self.window) == self.window.maxlen and sum(self.window) > self.max_fraction * len(self.window):
            return f"deadline: {sum(self.window)} of the last {len(self.window)} ticks late"
        return None
