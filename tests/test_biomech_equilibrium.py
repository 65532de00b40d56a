"""The vectorised Millard equilibrium (controller.biomech.equilibrium) against OpenSim's own.

Why these tests exist: the maps are generated with our numpy re-implementation of OpenSim's fibre-tendon
equilibrium (for speed), but OpenSim is the reference for what a tendon strain is. If our solver drifts from
OpenSim's (a curve, the pennation, the fibre's lower bound, the activation clamp, another OpenSim version), the
maps silently stop being OpenSim's maps; these tests fail instead. The bound is 0.001 % strain (measured:
~1e-10 % on the built-in model, the rest of the error being the curve tables' interpolation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import opensim as osim
import pytest

from controller.biomech.equilibrium import MillardEquilibrium, unsupported
from controller.biomech.evaluator import INVALID_EQUILIBRIUM, VALID, ModelSpec, StrainEvaluator

BOUND_PERCENT = 1e-3  # the agreement required, in % strain
ACTIVATIONS = (0.0, 0.005, 0.2, 0.5, 0.8, 1.0)  # 0 and 0.005 are clamped to minimum_activation (0.01)


@pytest.fixture(scope="module")
def opensim_evaluator() -> StrainEvaluator:
    return StrainEvaluator(ModelSpec(equilibrium="opensim", wrap_tolerance=None))


def test_every_muscle_at_sampled_poses_and_activations_agrees_with_opensim(opensim_evaluator: StrainEvaluator) -> None:
    ev = opensim_evaluator
    solver = MillardEquilibrium(ev._muscles)
    rng = np.random.default_rng(10)
    n = 150
    poses = np.column_stack([rng.uniform(-90, 98, n), rng.uniform(-20, 156, n), rng.uniform(0, 140, n)])
    poses[:3] = [(-90.0, 0.0, 0.0), (-80.0, 60.0, 0.0), (0.0, 0.0, 140.0)]  # the grid's corners
    worst = 0.0
    for activation in ACTIVATIONS:
        reference, lengths = [], []
        for pose in poses:
            reference.append(ev.muscle_strains(tuple(pose), activation))  # OpenSim: equilibrateMuscles per pose
            lengths.append([m.getLength(ev.state) for m in ev._muscles])
        ours = solver.solve(np.array(lengths), activation)
        assert ours.ok.all()
        worst = max(worst, float(np.max(np.abs(ours.strain_percent - np.array(reference)))))
    assert worst <= BOUND_PERCENT, f"max |vectorised - OpenSim| = {worst:.3g} % strain"


def slider_model(damping: float = 0.1) -> osim.Model:
    """One pennated Millard muscle (non-default curves) from ground to a body on a slider: path length = q.
    damping 0 is the classic (undamped) model: OpenSim then sets the active curve's minimum to 0.1, and a slack
    tendon takes all 200 iterations to reach the fibre's lower bound."""
    model = osim.Model()
    body = osim.Body("b", 1.0, osim.Vec3(0.0), osim.Inertia(0.01, 0.01, 0.01))
    model.addBody(body)
    joint = osim.SliderJoint("slide", model.getGround(), body)
    joint.upd_coordinates(0).setName("q")
    joint.upd_coordinates(0).setRangeMin(0.0)
    joint.upd_coordinates(0).setRangeMax(1.0)
    model.addJoint(joint)
    m = osim.Millard2012EquilibriumMuscle("m", 800.0, 0.06, 0.09, 0.35)  # N, m, m, rad
    m.upd_TendonForceLengthCurve().set_strain_at_one_norm_force(0.06)
    m.upd_FiberForceLengthCurve().set_strain_at_one_norm_force(0.5)
    m.set_fiber_damping(damping)
    m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0.0))
    m.addNewPathPoint("insertion", body, osim.Vec3(0.0))
    model.addForce(m)
    model.finalizeConnections()
    return model


@pytest.mark.parametrize("damping", [0.1, 0.0])
@pytest.mark.parametrize("activation", [0.0, 0.3, 1.0])
def test_a_pennated_muscle_from_slack_to_stretched_agrees_with_opensim(activation: float, damping: float) -> None:
    model = slider_model(damping)
    state = model.initSystem()
    muscle = osim.Millard2012EquilibriumMuscle.safeDownCast(model.getMuscles().get(0))
    q = model.getCoordinateSet().get("q")
    lengths = np.linspace(0.09, 0.09 + 0.06 * 1.9, 120)  # slack tendon and fibre at its bound ... far stretched
    reference = []
    for length in lengths:
        q.setValue(state, float(length))
        muscle.setActivation(state, activation)
        model.equilibrateMuscles(state)
        model.realizePosition(state)
        reference.append(100.0 * muscle.getTendonStrain(state))
    ours = MillardEquilibrium([muscle]).solve(lengths[:, None], activation)
    assert ours.ok.all()
    assert np.max(np.abs(ours.strain_percent[:, 0] - reference)) <= BOUND_PERCENT
    assert min(reference) < -10.0 and max(reference) > 5.0  # both ends are covered


def test_a_slice_gives_opensim_codes_and_strains() -> None:
    pe, se = np.array([-20.0, 40.0, 100.0, 156.0]), np.array([0.0, 52.0, 140.0])
    fast = StrainEvaluator(ModelSpec())
    reference = StrainEvaluator(ModelSpec(equilibrium="opensim"))
    for ar in (-90.0, 30.0):
        strain, codes = fast.slice(ar, pe, se, 0.3)
        ref_strain, ref_codes = reference.slice(ar, pe, se, 0.3)
        assert np.array_equal(codes, ref_codes)
        assert np.array_equal(np.isnan(strain), np.isnan(ref_strain))
        assert np.nanmax(np.abs(strain - ref_strain)) <= BOUND_PERCENT
    assert codes.shape == (4, 3) and strain.shape == (4, 3, 4)
    assert fast.describe()["equilibrium"].startswith("vectorised")
    assert reference.describe()["equilibrium"].startswith("opensim")


def test_a_pose_that_fails_is_recorded_and_the_others_are_computed(monkeypatch: pytest.MonkeyPatch) -> None:
    ev = StrainEvaluator(ModelSpec(wrap_tolerance=None))
    assert ev._equilibrium is not None
    real_set, real_solve = ev._set_pose, ev._equilibrium.solve
    calls = {"n": 0}

    def set_pose_failing_once(alpha: tuple[float, float, float]) -> osim.State:
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("assembly failed")  # what OpenSim raises
        return real_set(alpha)

    def solve_not_converging_on_the_last(lengths: np.ndarray, activation: float):  # type: ignore[no-untyped-def]
        out = real_solve(lengths, activation)
        out.ok[-1, 0] = False  # as after 200 iterations away from the fibre's lower bound
        return out

    monkeypatch.setattr(ev, "_set_pose", set_pose_failing_once)
    monkeypatch.setattr(ev._equilibrium, "solve", solve_not_converging_on_the_last)
    strain, codes = ev.slice(0.0, np.array([30.0]), np.array([10.0, 20.0, 30.0, 40.0]), 0.0)
    assert codes.tolist() == [[VALID, INVALID_EQUILIBRIUM, VALID, INVALID_EQUILIBRIUM]]
    assert np.isfinite(strain[0, [0, 2]]).all() and np.isnan(strain[0, [1, 3]]).all()


def test_muscles_it_does_not_cover_are_named_and_left_to_opensim() -> None:
    thelen = osim.Thelen2003Muscle("thelen", 100.0, 0.1, 0.1, 0.0)
    rigid = osim.Millard2012EquilibriumMuscle("rigid", 100.0, 0.1, 0.1, 0.0)
    rigid.set_ignore_tendon_compliance(True)
    elastic = osim.Millard2012EquilibriumMuscle("elastic", 100.0, 0.1, 0.1, 0.0)
    names = unsupported([thelen, rigid, elastic])
    assert len(names) == 2 and names[0].startswith("thelen (Thelen2003Muscle") and names[1] == "rigid (rigid tendon)"
    with pytest.raises(ValueError, match="thelen"):
        MillardEquilibrium([thelen])


def test_cli_generates_the_same_maps_with_either_equilibrium(tmp_path: Path) -> None:
    from app.cli import main

    grid = ["--ar", "-90:-86:4", "--pe", "-20:-16:4", "--se", "48:56:4", "--quiet"]
    arrays = {}
    for method in ("vectorised", "opensim"):
        out = tmp_path / f"{method}.npz"
        assert main(["maps", "generate", "--model", "built-in", "--out", str(out), "--equilibrium", method, *grid]) == 0
        with np.load(out) as f:
            arrays[method] = (f["strain"], f["valid"])
    (fast, fast_valid), (ref, ref_valid) = arrays["vectorised"], arrays["opensim"]
    assert np.array_equal(fast_valid, ref_valid)
    assert np.max(np.abs(fast - ref)) <= BOUND_PERCENT
