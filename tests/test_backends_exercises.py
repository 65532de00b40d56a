"""The exercises' plans and the simulated patient who follows them (exercises.py, patient_drive.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.backends import EFFORT_MAX_NM, Intention, Move, PatientDrive, Persistence, get_scenario
from controller.backends.exercises import EXERCISES, moves_for, plan_at
from controller.control.modes import ExerciseMode
from controller.errors import BackendError
from controller.maps import StrainMapSet
from controller.safety import SafetyField
from controller.zones import compute_zones

DEMO_MODES = {"exp1": ExerciseMode("fixed_ar", -90.0), "exp2": ExerciseMode("fixed_position", None, 60.0, 40.0)}


@pytest.mark.parametrize("name", sorted(EXERCISES))
def test_plans_are_smooth_within_the_range_and_seeded(name: str) -> None:
    sc = get_scenario(name)
    t = np.arange(0.0, sc.duration_s, 0.01)
    path = np.array([sc.target(x) for x in t])  # (n, 3)
    np.testing.assert_allclose(path[0], sc.start_deg)
    assert np.all(np.abs(np.diff(path, axis=0)) < 0.6), name  # < 60 deg/s on every angle: a patient's pace
    assert np.all((path[:, 0] >= -90) & (path[:, 0] <= 90) & (path[:, 1] >= -20) & (path[:, 1] <= 160))
    assert np.all((path[:, 2] >= 0) & (path[:, 2] <= 144))
    a, b, c = get_scenario(name, 3), get_scenario(name, 3), get_scenario(name, 4)
    np.testing.assert_array_equal(a.target(7.3), b.target(7.3))
    assert not np.allclose(a.target(7.3), c.target(7.3)) and a.duration_s != sc.duration_s


def test_the_thesis_experiments_hold_what_the_thesis_holds() -> None:
    for name, held, value in (("exp1", [0], [-90.0]), ("exp2", [1, 2], [60.0, 40.0])):
        start, moves = moves_for(name)
        waypoints = np.array([start] + [m.goal_deg for m in moves])
        assert np.all(waypoints[:, held] == value), name
    assert moves_for("exp1")[0].tolist() == [-90.0, 65.0, 55.0]  # thesis III.B
    exp2 = np.array([m.goal_deg for m in moves_for("exp2")[1]])
    assert moves_for("exp2")[0][0] == 22.0 and exp2[:, 0].max() > 60 and exp2[:, 0].min() < -20  # from 22
    start, moves = moves_for("exp3")
    assert start.tolist() == [-62.0, 94.5, 56.0] and moves[0].goal_deg[0] == -34.0  # thesis Fig. 10
    ars = np.array([get_scenario("exp3").target(t)[0] for t in np.arange(0.0, 30.0, 0.1)])
    assert len(np.unique(np.round((ars + 90) / 4))) >= 8  # through several AR maps (the thesis: eight)


@pytest.fixture(scope="module")
def demo_field() -> SafetyField:
    maps = StrainMapSet.load(Path(__file__).resolve().parents[1] / "profiles" / "demo" / "strainmaps.npz")
    return SafetyField(compute_zones(maps, 2.4))


@pytest.mark.parametrize("name", sorted(EXERCISES))
def test_on_the_demo_patient_each_plan_starts_safe_and_crosses_a_zone(name: str, demo_field: SafetyField) -> None:
    sc, mode = get_scenario(name), DEMO_MODES.get(name, ExerciseMode())
    unsafe = [demo_field.reference(mode.safety_input(sc.target(t))).unsafe for t in np.arange(0, sc.duration_s, 0.1)]
    assert not unsafe[0] and any(unsafe), name


def drive(moves: list[Move], **kw: float) -> PatientDrive:
    return PatientDrive(np.zeros(3), moves, Intention(), Persistence(**kw))


def test_the_patient_goes_on_once_at_the_goal() -> None:
    d = drive([Move((0.0, 10.0, 0.0), 1.0, 0.2), Move((0.0, 0.0, 0.0), 1.0, 0.0)])
    for k in range(100):  # the path: they follow it exactly
        d.torque(0.01 * k, 0.01, plan_at(np.zeros(3), [Move((0.0, 10.0, 0.0), 1.0, 0.2)], 0.01 * k), np.zeros(3))
    assert d.move_index == 0
    for k in range(100, 125):
        d.torque(0.01 * k, 0.01, np.array([0.0, 10.0, 0.0]), np.zeros(3))
    assert d.move_index == 1 and d.gave_up == 0


def test_a_held_patient_pushes_with_the_bounded_effort_then_gives_up() -> None:
    d = drive([Move((0.0, 40.0, 0.0), 1.0, 0.0), Move((0.0, 0.0, 0.0), 1.0)], push_nm=6.0, persist_s=2.0, ramp_s=0.5)
    held = np.array([0.0, 35.0, 0.0])  # 5 deg short: the robot keeps them there
    norms = []
    t = 0.0
    while d.move_index == 0 and t < 10.0:
        norms.append(float(np.linalg.norm(d.torque(t, 0.01, held, np.zeros(3)))))
        t += 0.01
    assert d.gave_up == 1 and 3.4 < t < 3.6  # the path arrives at 1 s; ramp 0.5 s + push 2 s; then they give up
    pushing = norms[int(1.0 / 0.01) :]  # from the moment their own path has arrived
    assert max(pushing) == pytest.approx(6.0) and max(norms) <= Intention().tau_max
    assert pushing[5] < 2.0 and np.all(np.diff(pushing) < 0.2)  # the effort rises over the ramp, it does not step
    d.torque(t, 0.01, held, np.zeros(3))  # the next move starts from where they are: their goal does not jump
    np.testing.assert_allclose(d.goal_deg, held, atol=0.5)


def test_effort_is_bounded() -> None:
    with pytest.raises(BackendError, match="push_nm must be in"):
        PatientDrive(np.zeros(3), [], Intention(), Persistence(push_nm=EFFORT_MAX_NM + 1))
    with pytest.raises(BackendError, match="tau_max must be in"):
        PatientDrive(np.zeros(3), [], Intention(tau_max=float("nan")))
