"""Paths of intention: what the simulated patient sets out to do, as a list of moves between poses.

A Move is a goal pose alpha = [AR, PE, SE] (deg), the time the patient takes to get there at their own pace (s),
and how long they stay once there (s). The patient plans each move from where they actually are to its goal on a
minimum-jerk (quintic) path, so a goal that the robot keeps them from only delays the plan (patient_drive.py);
`planned_target` is the path when nothing stops them. A seed varies each move's duration (+-15 %) and goal
(+-2 deg per angle), as one repetition of a real exercise differs from the next; seed 0 is the plan as written.

Exercises (on any patient; the goals lie inside the range of motion of the maps and within what the robot reaches
at the demo placement, docs/robot.md: PE about 20..130, SE 0..100). The sign of AR as in the strain maps: toward
-90 is external rotation, toward +90 internal rotation.

    flexion       forward flexion near the sagittal plane (PE 80 -> 105 at the top, the arm drifting toward the
                  midline as it rises), AR -30, SE 20 -> 100 -> 20, three repetitions
    scaption      elevation in the scapular plane (PE 40), AR +20, SE 25 -> 100, then down to the side (SE 8) and
                  back to 25, twice
    abduction     elevation near the frontal plane (PE 25; the robot does not reach PE 0), AR +30, SE 20 -> 70 ->
                  5 (down to the side) -> 20, twice
    rotation_low  external then internal rotation with the arm low (SE 20, PE 50): AR 0 -> -70 -> +45 -> 0, twice
    rotation_90   external then internal rotation at 90 deg of elevation (SE 90, PE 100): AR -10 -> -85 -> +40 ->
                  -10, twice
    reach         reaching to six targets across the workspace (high front, across the body, out to the side,
                  low front, high across, back to rest), their order drawn by the seed
    exp1          thesis III.B: AR held at -90 (fixed_ar); from [-90, 65, 55] a tour of the map: up and across
                  to high PE, down to the bottom edge (SE 3), across at low SE and back
    exp2          thesis III.C: PE, SE held at [60, 40] (fixed_position); AR explored from 22: out to +66, back
                  through 22 to -30, and back to 22
    registration  a therapist moving the arm for the shoulder registration (controller.registration, in the
                  transparent mode): from [0, 40, 25] up in the scapular plane to SE 95, across to PE 115, down
                  to SE 25, back across at SE 60 with AR to -40 and +30, and once more diagonally (about 20 s)
    exp3          thesis III.D, like Fig. 10: from [-62, 94.5, 56] AR quickly to -34 (2.5 s) while PE rises to
                  102, slowly back to -62 while SE rises to 81 (PE 88), then on to AR -14 at [80, 30] and back
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np


class Move(NamedTuple):
    """goal_deg (3,) [AR, PE, SE]; duration_s: time to get there at the patient's pace (> 0); hold_s: stay there."""

    goal_deg: tuple[float, float, float]
    duration_s: float
    hold_s: float = 0.5


class Exercise(NamedTuple):
    """start_deg (3,) [AR, PE, SE]; moves in order; repeat: how many times the moves run (>= 1)."""

    start_deg: tuple[float, float, float]
    moves: tuple[Move, ...]
    repeat: int = 1


def quintic(x: float) -> float:
    """Smooth 0 -> 1 on x in [0, 1] with zero velocity and acceleration at both ends (minimum jerk)."""
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def _m(ar: float, pe: float, se: float, duration_s: float, hold_s: float = 0.5) -> Move:
    return Move((ar, pe, se), duration_s, hold_s)


_REST = (-10.0, 50.0, 30.0)
_REACH_TARGETS = (
    _m(-20.0, 85.0, 95.0, 3.0, 1.0),  # high, in front
    _m(-50.0, 125.0, 70.0, 3.0, 1.0),  # across the body
    _m(10.0, 30.0, 60.0, 3.0, 1.0),  # out to the side
    _m(20.0, 70.0, 10.0, 2.5, 1.0),  # low, in front (toward the pocket)
    _m(-40.0, 115.0, 90.0, 3.0, 1.0),  # high, across
)

EXERCISES: dict[str, Exercise] = {
    "flexion": Exercise(
        (-30.0, 80.0, 20.0), (_m(-30.0, 105.0, 100.0, 4.0, 1.0), _m(-30.0, 80.0, 20.0, 4.0, 1.0)), repeat=3
    ),
    "scaption": Exercise(
        (20.0, 40.0, 25.0),
        (_m(20.0, 35.0, 100.0, 4.0, 1.0), _m(20.0, 40.0, 8.0, 4.5, 1.0), _m(20.0, 40.0, 25.0, 1.5, 0.5)),
        repeat=2,
    ),
    "abduction": Exercise(
        (30.0, 25.0, 20.0),
        (_m(30.0, 25.0, 70.0, 3.0, 1.0), _m(30.0, 25.0, 5.0, 3.5, 1.0), _m(30.0, 25.0, 20.0, 1.5, 0.5)),
        repeat=2,
    ),
    "rotation_low": Exercise(
        (0.0, 50.0, 20.0),
        (_m(-70.0, 50.0, 20.0, 3.5, 1.0), _m(45.0, 50.0, 20.0, 5.0, 1.0), _m(0.0, 50.0, 20.0, 2.5, 0.5)),
        repeat=2,
    ),
    "rotation_90": Exercise(
        (-10.0, 100.0, 90.0),
        (_m(-85.0, 100.0, 90.0, 3.5, 1.0), _m(40.0, 100.0, 90.0, 5.0, 1.0), _m(-10.0, 100.0, 90.0, 2.5, 0.5)),
        repeat=2,
    ),
    "reach": Exercise(_REST, _REACH_TARGETS, repeat=1),  # the order is drawn per seed; rest after each target
    "exp1": Exercise(
        (-90.0, 65.0, 55.0),
        (
            _m(-90.0, 120.0, 80.0, 4.5),
            _m(-90.0, 70.0, 90.0, 4.0),
            _m(-90.0, 60.0, 3.0, 6.0, 1.0),
            _m(-90.0, 100.0, 6.0, 4.0),
            _m(-90.0, 130.0, 40.0, 4.5, 1.0),
            _m(-90.0, 65.0, 55.0, 4.5),
        ),
        repeat=2,
    ),
    "exp2": Exercise(
        (22.0, 60.0, 40.0),
        (
            _m(66.0, 60.0, 40.0, 5.0, 1.0),
            _m(22.0, 60.0, 40.0, 4.0),
            _m(-30.0, 60.0, 40.0, 4.5, 1.0),
            _m(22.0, 60.0, 40.0, 4.5, 1.0),
        ),
        repeat=2,
    ),
    "registration": Exercise(
        (0.0, 40.0, 25.0),
        (
            _m(0.0, 40.0, 95.0, 3.0, 0.3),
            _m(-20.0, 115.0, 95.0, 3.0, 0.3),
            _m(-20.0, 115.0, 25.0, 3.0, 0.3),
            _m(-40.0, 75.0, 60.0, 2.5, 0.3),
            _m(30.0, 30.0, 60.0, 2.5, 0.3),
            _m(0.0, 90.0, 85.0, 3.0, 0.5),
        ),
    ),
    "exp3": Exercise(
        (-62.0, 94.5, 56.0),
        (
            _m(-34.0, 102.0, 60.0, 2.5, 0.5),
            _m(-62.0, 88.0, 81.0, 6.0, 1.0),
            _m(-14.0, 80.0, 30.0, 5.0, 1.0),
            _m(-62.0, 94.5, 56.0, 5.0, 1.0),
        ),
        repeat=2,
    ),
}


def moves_for(name: str, seed: int = 0) -> tuple[np.ndarray, tuple[Move, ...]]:
    """(start_deg (3,), the moves in order) of exercise `name` for a seed: the repetitions unrolled, and for
    seed != 0 each move's duration and goal varied (the last goal of the session's plan is kept as written)."""
    ex = EXERCISES[name]
    rng = np.random.default_rng(seed)
    if name == "reach":
        order = rng.permutation(len(ex.moves)) if seed else np.arange(len(ex.moves))
        rest = _m(*_REST, 2.5, 1.0)
        moves: list[Move] = [m for i in order for m in (ex.moves[int(i)], rest)]
    else:
        moves = list(ex.moves) * ex.repeat
    if seed:
        moves = [
            Move(
                tuple(float(v) for v in np.asarray(m.goal_deg) + rng.uniform(-2.0, 2.0, size=3)),  # type: ignore[arg-type]
                m.duration_s * float(rng.uniform(0.85, 1.15)),
                m.hold_s,
            )
            for m in moves
        ]
        moves[-1] = moves[-1]._replace(goal_deg=(ex.moves[-1] if name != "reach" else rest).goal_deg)
    return np.array(ex.start_deg, dtype=float), tuple(moves)


def plan_duration_s(moves: Sequence[Move]) -> float:
    """The length of a plan when nothing stops the patient, s."""
    return float(sum(m.duration_s + m.hold_s for m in moves))


def planned_target(start_deg: np.ndarray, moves: Sequence[Move]) -> np.ndarray:
    """(n_moves + 1, 3) the waypoints of a plan, start first (for planned paths and tests)."""
    return np.vstack([np.asarray(start_deg, dtype=float)] + [np.asarray(m.goal_deg, dtype=float) for m in moves])


def plan_at(start_deg: np.ndarray, moves: Sequence[Move], t: float) -> np.ndarray:
    """(3,) deg: the planned pose at t s when every move arrives on time (the last goal held afterwards)."""
    prev = np.asarray(start_deg, dtype=float)
    for m in moves:
        goal = np.asarray(m.goal_deg, dtype=float)
        if t < m.duration_s:
            return prev + (goal - prev) * quintic(t / m.duration_s)
        t -= m.duration_s + m.hold_s
        if t < 0.0:
            return goal.copy()
        prev = goal
    return prev.copy()
