"""Scenarios of the simulated patient: a start pose and a moving target alpha(t), as in the thesis's experiments.

alpha = [AR, PE, SE] in degrees; t in s from the start. Targets are smooth (C2) and stay inside the
range of motion of the strain maps. The patient pulls toward target(t) (patient.Intention); the robot
may keep them away from it: the target is what the patient wants, not where they end up.

    exp1     AR held at -90, start [-90, 65, 55] (thesis III.B); PE 55..85 (period 13 s) and SE 5..85
             (period 20 s) sweep a Lissajous figure; it crosses the low-SE zone of the reference maps
    exp2     PE, SE held at [60, 40]; AR from 22 up to 50 and back in 20 s, thesis III.C
    exp3     all free, like thesis Fig. 10: AR -62 -> -34 in 3 s, then back to -62 by 15 s; PE 94.5 -> 92.5;
             SE 56 -> 81
    explore  random smooth targets (three sines per angle, seeded), AR -60..40, PE 30..110, SE 30..90
    passive  no intention (zero torque), starting at [0, 60, 45]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal, NamedTuple, get_args

import numpy as np

from controller.errors import BackendError

Target = Callable[[float], np.ndarray]


class Scenario(NamedTuple):
    """name; start_deg (3,) [AR, PE, SE]; target(t s) -> (3,) deg; passive: no patient torque;
    duration_s: the length of its motion (the target holds or repeats after)."""

    name: str
    start_deg: np.ndarray
    target: Target
    passive: bool
    duration_s: float


def _quintic(x: float) -> float:
    """Smooth 0 -> 1 on x in [0, 1] with zero velocity and acceleration at both ends."""
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


_EXP1_PE_PHASE = math.asin(-1.0 / 3.0)  # rad: PE(0) = 65
_EXP1_SE_PHASE = math.asin(0.25)  # rad: SE(0) = 55


def _exp1(t: float) -> np.ndarray:
    pe = 70.0 + 15.0 * math.sin(2 * math.pi * t / 13.0 + _EXP1_PE_PHASE)
    se = 45.0 + 40.0 * math.sin(2 * math.pi * t / 20.0 + _EXP1_SE_PHASE)
    return np.array([-90.0, pe, se])


def _exp2(t: float) -> np.ndarray:
    return np.array([22.0 + 14.0 * (1.0 - math.cos(2 * math.pi * t / 20.0)), 60.0, 40.0])


def _exp3(t: float) -> np.ndarray:
    ar = -62.0 + 28.0 * (_quintic(t / 3.0) - _quintic((t - 3.0) / 12.0))
    s = _quintic(t / 15.0)
    return np.array([ar, 94.5 - 2.0 * s, 56.0 + 25.0 * s])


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


ScenarioName = Literal["exp1", "exp2", "exp3", "explore", "passive"]
SCENARIOS: tuple[ScenarioName, ...] = get_args(ScenarioName)


def get_scenario(name: str, seed: int = 0) -> Scenario:
    """The scenario `name` (one of SCENARIOS); `seed` drives 'explore'. BackendError lists the valid names."""
    if name == "explore":
        target = _explore(int(seed))
    else:
        table: dict[str, Target] = {"exp1": _exp1, "exp2": _exp2, "exp3": _exp3, "passive": _passive}
        if name not in table:
            raise BackendError(f"unknown scenario {name!r}; valid scenarios: {', '.join(SCENARIOS)}")
        target = table[name]
    duration = {"exp1": 260.0, "exp2": 20.0, "exp3": 15.0, "explore": 60.0, "passive": 0.0}[name]
    start = target(0.0)
    start.setflags(write=False)
    return Scenario(name, start, target, name == "passive", duration)
