"""PatientDrive: the simulated patient working through a plan of moves, pushing when held and giving up.

Each tick the patient pulls toward their current goal with patient.Intention (a damped PD, |tau| <= tau_max, the
effort bound in Nm). The goal moves from where the patient was when the move began to the move's goal on a
minimum-jerk path over the move's duration (exercises.Move), then rests there. Once at the goal (within
`reach_tol_deg`) the patient stays hold_s and goes on with the next move.

When something keeps them from the goal (the robot's guidance), they push: from the moment their own path has
arrived and they have not (farther than reach_tol_deg from the goal), their effort rises over `ramp_s` to
`push_nm` (never above the bound tau_max), straight at the goal; after `persist_s` of that they give up and go on
with the next move, from where they are, letting go of their push over `ramp_s`. Distances are Euclidean over
[AR, PE, SE] in degrees; torques [tau_AR, tau_PE, tau_SE] in Nm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from controller.backends.exercises import Move, quintic
from controller.backends.patient import Intention
from controller.errors import BackendError

EFFORT_MAX_NM = 15.0  # the most a simulated patient pulls or pushes with (norm of [tau_AR, tau_PE, tau_SE]), Nm


class Persistence(NamedTuple):
    """How the patient behaves when held: push_nm, the effort they push with (Nm, capped at the intention's
    tau_max; 6 Nm: a patient asked to go as far as is comfortable pushes gently); persist_s (s) pushing before
    giving up; ramp_s (s) to reach push_nm; reach_tol_deg: close enough to a goal."""

    push_nm: float = 6.0
    persist_s: float = 3.0
    ramp_s: float = 0.5
    reach_tol_deg: float = 3.0


class PatientDrive:
    """The patient's torque for a plan. start_deg (3,); moves; intention (effort bound tau_max, Nm); persistence."""

    def __init__(
        self,
        start_deg: np.ndarray,
        moves: Sequence[Move],
        intention: Intention,
        persistence: Persistence | None = None,
    ) -> None:
        persistence = persistence or Persistence()
        for name, value in (("tau_max", intention.tau_max), ("push_nm", persistence.push_nm)):
            if not (math.isfinite(value) and 0.0 <= value <= EFFORT_MAX_NM):
                raise BackendError(f"the patient's {name} must be in [0, {EFFORT_MAX_NM:g}] Nm, got {value!r}")
        if any(m.duration_s <= 0.0 or m.hold_s < 0.0 for m in moves):
            raise BackendError("every move needs duration_s > 0 and hold_s >= 0")
        self._moves = tuple(moves)
        self._intention = intention
        self._p = persistence
        self._index = 0
        self._from = np.array(start_deg, dtype=float)
        self._t_move = 0.0  # when the current move began, s
        self._t_reached: float | None = None
        self._held_s = 0.0
        self._release: tuple[float, np.ndarray] | None = None  # (when, torque) they gave up with
        self.gave_up = 0  # moves abandoned because the patient was held
        self.goal_deg = self._from.copy()

    @property
    def move_index(self) -> int:
        """The move in progress (len(moves) when the plan is done)."""
        return self._index

    def _next(self, t: float, alpha: np.ndarray) -> None:
        self._index += 1
        self._from = alpha.copy()
        self._t_move, self._t_reached, self._held_s = t, None, 0.0

    def torque(self, t: float, dt: float, alpha_deg: np.ndarray, dalpha_deg_s: np.ndarray) -> np.ndarray:
        """[tau_AR, tau_PE, tau_SE] (3,) Nm at t s (control period dt s), the patient at alpha, dalpha (deg, deg/s)."""
        alpha = np.asarray(alpha_deg, dtype=float)
        if self._index >= len(self._moves):
            self.goal_deg = np.asarray(self._moves[-1].goal_deg, dtype=float) if self._moves else self._from
            return self._intention.torque(alpha, dalpha_deg_s, self.goal_deg)
        move = self._moves[self._index]
        goal = np.asarray(move.goal_deg, dtype=float)
        s = (t - self._t_move) / move.duration_s
        self.goal_deg = self._from + (goal - self._from) * quintic(s)
        tau = self._intention.torque(alpha, dalpha_deg_s, self.goal_deg)
        dist = float(np.linalg.norm(goal - alpha))
        if dist <= self._p.reach_tol_deg and s >= 1.0:
            self._t_reached = t if self._t_reached is None else self._t_reached
            if t - self._t_reached >= move.hold_s:
                self._next(t, alpha)
            return tau
        if s >= 1.0:  # their own path has arrived, they have not: held (or slow)
            self._held_s += dt
            if self._held_s > 0.0:
                push = min(self._p.push_nm, self._intention.tau_max)
                level = push * min(1.0, self._held_s / self._p.ramp_s)
                norm = float(np.linalg.norm(tau))
                if norm < level:  # push straight at the goal with the rising effort (never above tau_max)
                    err = goal - alpha
                    tau = err * (level / float(np.linalg.norm(err)))
            if self._held_s >= self._p.persist_s + self._p.ramp_s:
                self.gave_up += 1
                self._next(t, alpha)
                self._release = (t, tau.copy())  # they let go over ramp_s, not at once
        if self._release is not None:
            t0, tau0 = self._release
            w = 1.0 - (t - t0) / self._p.ramp_s
            if w <= 0.0:
                self._release = None
            else:
                tau = tau + (tau0 - tau) * w
        return tau
