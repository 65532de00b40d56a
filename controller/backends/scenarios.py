"""Scenarios of the simulated patient: a start pose, a plan of moves and its planned target alpha(t).

alpha = [AR, PE, SE] in degrees; t in s from the start. The patient pulls toward their goal (patient.Intention,
patient_drive.PatientDrive): the target is what the patient wants, not where they end up; held by the robot,
they push with their bounded effort and give up after a while. Targets are smooth (C2) and stay inside the
range of motion of the strain maps.

    flexion, scaption, abduction, rotation_low, rotation_90, reach, exp1, exp2, exp3, registration
             plans of moves at the patient's pace (exercises.py describes each); `target` is the plan when
             nothing stops the patient; the seed varies pace and goals (seed 0: as written)
    explore  random smooth targets (three sines per angle, seeded), AR -60..40, PE 30..110, SE 30..90
    passive  no intention (zero torque), starting at [0, 60, 45]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal, NamedTuple, get_args

import numpy as np

from controller.backends.exercises import EXERCISES, Move, moves_for, plan_at, plan_duration_s
from controller.errors import BackendError

Target = Callable[[float], np.ndarray]


class Scenario(NamedTuple):
    """name; start_deg (3,) [AR, PE, SE]; target(t s) -> (3,) deg, the plan; passive: no patient torque;
    duration_s: the length of its motion (the target holds or repeats after); moves: the plan's moves (empty
    for explore and passive, whose target is a function of time only)."""

    name: str
    start_deg: np.ndarray
    target: Target
    passive: bool
    duration_s: float
    moves: tuple[Move, ...] = ()


def _explore(seed: int) -> Target:
    rng = np.random.default_rng(seed)
    centre, half = np.array([-10.0, 70.0, 60.0]), np.array([50.0, 40.0, 30.0])  # deg
    freq = rng.uniform(0.02, 0.12, size=(3, 3))  # Hz, (angle, sine)
    phase = rng.uniform(0.0, 2 * math.pi, size=(3, 3))
    weight = rng.dirichlet(np.ones(3), size=3)  # (angle, sine), rows sum to 1: |sum| <= 1

    def target(t: float) -> np.ndarray:
        return centre + half * (weight * np.sin(2 * math.pi * freq * t + phase)).sum(axis=1)

    return target


def _passive(t: float) -> np.ndarray:
    return np.array([0.0, 60.0, 45.0])


ScenarioName = Literal[
    "flexion", "scaption", "abduction", "rotation_low", "rotation_90", "reach", "exp1", "exp2", "exp3", "explore",
    "passive", "registration",
]  # fmt: skip
SCENARIOS: tuple[ScenarioName, ...] = get_args(ScenarioName)


def get_scenario(name: str, seed: int = 0) -> Scenario:
    """The scenario `name` (one of SCENARIOS); `seed` varies it (its pace and goals; explore's sines).
    BackendError lists the valid names."""
    if name in EXERCISES:
        start, moves = moves_for(name, int(seed))
        start.setflags(write=False)

        def planned(t: float) -> np.ndarray:
            return plan_at(start, moves, t)

        return Scenario(name, start, planned, False, plan_duration_s(moves), moves)
    if name == "explore":
        target, duration = _explore(int(seed)), 60.0
    elif name == "passive":
        target, duration = _passive, 0.0
    else:
        raise BackendError(f"unknown scenario {name!r}; valid scenarios: {', '.join(SCENARIOS)}")
    start = target(0.0)
    start.setflags(write=False)
    return Scenario(name, start, target, name == "passive", duration)
