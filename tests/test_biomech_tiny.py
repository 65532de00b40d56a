"""A tiny model built in code, checked by hand: one muscle over a wrap cylinder on a pin joint.

Geometry (m, rad): a cylinder of radius r at the origin, axis z, fixed to ground; the origin point on
ground at (0, d, 0); the insertion on the arm at (0, -d, 0) in the arm frame, the arm rotating by q about z.
The path wraps the +x side, so its length is 2 sqrt(d^2 - r^2) + r (pi - q - 2 acos(r / d)), and the
tendon strain OpenSim reports must be (L - l_fibre cos(pennation) - L_slack) / L_slack.
Three more pins (on separate dummy bodies) give the AR and PE coordinates, which must not change the strain,
and one more coordinate to hold at a value.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import opensim as osim
import pytest

from controller.biomech.evaluator import CoordinateMap, ModelSpec, StrainEvaluator
from controller.biomech.tendon_groups import TendonGroups

R_M, D_M = 0.03, 0.10
SLACK_M, OPTIMAL_M = 0.12, 0.08


def tiny_model() -> osim.Model:
    model = osim.Model()
    model.setName("tiny")
    zero = osim.Vec3(0.0)
    arm = osim.Body("arm", 1.0, zero, osim.Inertia(0.01, 0.01, 0.01))
    dummy1 = osim.Body("dummy1", 1.0, zero, osim.Inertia(0.01, 0.01, 0.01))
    dummy2 = osim.Body("dummy2", 1.0, zero, osim.Inertia(0.01, 0.01, 0.01))
    dummy3 = osim.Body("dummy3", 1.0, zero, osim.Inertia(0.01, 0.01, 0.01))
    for b in (arm, dummy1, dummy2, dummy3):
        model.addBody(b)
    joints = [
        osim.PinJoint("j_se", model.getGround(), zero, zero, arm, zero, zero),
        osim.PinJoint("j_ar", model.getGround(), osim.Vec3(1, 0, 0), zero, dummy1, zero, zero),
        osim.PinJoint("j_pe", dummy1, zero, zero, dummy2, zero, zero),
        osim.PinJoint("j_ex", dummy2, zero, zero, dummy3, zero, zero),
    ]
    for j, name in zip(joints, ("q", "ar_c", "pe_c", "ex_c"), strict=True):
        j.upd_coordinates(0).setName(name)
        model.addJoint(j)
    cyl = osim.WrapCylinder()
    cyl.setName("cyl")
    cyl.set_radius(R_M)
    cyl.set_length(0.2)
    cyl.set_quadrant("+x")
    model.getGround().addWrapObject(cyl)
    m = osim.Millard2012EquilibriumMuscle("m", 500.0, OPTIMAL_M, SLACK_M, 0.0)
    m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0, D_M, 0))
    m.addNewPathPoint("insertion", arm, osim.Vec3(0, -D_M, 0))
    m.updGeometryPath().addPathWrap(cyl)
    model.addForce(m)
    model.finalizeConnections()
    return model


def hand_length(q: float) -> float:
    return 2 * math.sqrt(D_M**2 - R_M**2) + R_M * (math.pi - q - 2 * math.acos(R_M / D_M))


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tiny") / "tiny.osim"
    tiny_model().printToXML(str(path))
    return path


def _spec(path: Path, **kw: object) -> ModelSpec:
    groups = TendonGroups.create({"supraspinatus": ["m"]})
    return ModelSpec(model=str(path), coordinates=CoordinateMap("ar_c", "pe_c", "q"), groups=groups, **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("q_deg", [-20.0, 0.0, 15.0, 30.0])
def test_strain_is_the_hand_computed_wrap_length_minus_fibre_over_slack(tiny_file: Path, q_deg: float) -> None:
    ev = StrainEvaluator(_spec(tiny_file))
    strain = ev.muscle_strains((0.0, 0.0, q_deg), 0.0)[0]  # percent
    m = ev.model.getMuscles().get("m")
    length = m.getLength(ev.state)
    assert length == pytest.approx(hand_length(math.radians(q_deg)), abs=1e-6)
    fibre_along_tendon = m.getFiberLength(ev.state) * math.cos(m.getPennationAngle(ev.state))
    assert strain == pytest.approx(100 * (length - fibre_along_tendon - SLACK_M) / SLACK_M, abs=1e-9)
    # equilibrium: the tendon carries the fibre's force
    assert m.getTendonForce(ev.state) == pytest.approx(m.getFiberForceAlongTendon(ev.state), rel=1e-4, abs=1e-6)


def test_other_coordinates_do_not_change_it_and_activation_stretches_the_tendon(tiny_file: Path) -> None:
    ev = StrainEvaluator(_spec(tiny_file))
    base = ev.muscle_strains((0.0, 0.0, 10.0), 0.0)
    assert np.allclose(ev.muscle_strains((40.0, -30.0, 10.0), 0.0), base, atol=1e-12)
    assert ev.muscle_strains((0.0, 0.0, 10.0), 0.5)[0] > base[0]


def test_slice_shapes_and_validity(tiny_file: Path) -> None:
    ev = StrainEvaluator(_spec(tiny_file))
    strain, codes = ev.slice(0.0, np.array([0.0, 5.0]), np.array([-10.0, 0.0, 10.0]), 0.0)
    assert strain.shape == (2, 3, 1) and codes.shape == (2, 3) and not codes.any()
    assert np.all(np.diff(strain[0, :, 0]) < 0)  # q up -> path shorter -> less strain


def test_cli_generates_maps_of_any_model_with_its_own_names(tiny_file: Path, tmp_path: Path) -> None:
    from app.cli import main
    from controller.maps import StrainMapSet

    groups = tmp_path / "groups.json"
    groups.write_text('{"supraspinatus": ["m"]}')
    out = tmp_path / "tiny.npz"
    argv = ["maps", "generate", "--model", str(tiny_file), "--out", str(out), "--quiet", "--groups", str(groups)]
    argv += ["--coordinates", "ar_c,pe_c,q", "--ar", "0:4:4", "--pe", "0:4:4", "--se", "-10:10:10"]
    assert main([*argv, "--set", "ex_c=5"]) == 0
    maps = StrainMapSet.load(out)
    assert maps.tendons == ("supraspinatus",) and maps.strain.shape == (2, 2, 3, 1)
    ev = StrainEvaluator(_spec(tiny_file))
    assert maps.strain[1, 0, 2, 0] == pytest.approx(ev.muscle_strains((4.0, 0.0, 10.0), 0.0)[0], abs=1e-9)
    assert maps.meta.details["other_coordinates"] == {"ex_c": 5.0}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--coordinates", "ar_c,pe_c,shoulder_elv"], "['shoulder_elv'] not in the model; its coordinates: ['q',"),
        (["--coordinates", "ar_c,pe_c,q", "--set", "elbow=3"], "['elbow'] not in the model"),
        (["--coordinates", "ar_c,pe_c,q", "--set", "q"], "expected COORDINATE=VALUE"),
        (["--coordinates", "ar_c,pe_c,q", "--set", "q=3"], "'q' is mapped to AR, PE or SE; it cannot also be set"),
        (["--coordinates", "ar_c,q"], "expected 3 comma-separated names"),
        (["--coordinates", "ar_c,pe_c,q"], "['Supraspinatus_A', 'Supraspinatus_P', 'Infraspinatus_I'"),
    ],
)
def test_cli_names_what_the_model_has(
    tiny_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    from app.cli import main

    argv = ["maps", "generate", "--model", str(tiny_file), "--out", str(tmp_path / "m.npz"), "--quiet"]
    assert main([*argv, "--ar", "0:4:4", "--pe", "0:4:4", "--se", "0:4:4", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_progress_callback_reaches_the_total(tiny_file: Path, tmp_path: Path) -> None:
    from controller.biomech import GenerationRequest, generate

    seen: list[tuple[int, int]] = []
    axes = (np.array([0.0, 4.0, 8.0]), np.array([0.0, 4.0]), np.array([0.0, 5.0]))
    generate(
        GenerationRequest(_spec(tiny_file), *axes),
        tmp_path / "m.npz",
        progress=False,
        on_progress=lambda d, t: seen.append((d, t)),
    )
    assert seen == [(4, 12), (8, 12), (12, 12)]


def test_a_pose_opensim_cannot_solve_is_recorded_and_the_next_one_is_computed(tiny_file: Path) -> None:
    ev = StrainEvaluator(_spec(tiny_file, other_coordinates=(("ex_c", 5.0),), equilibrium="opensim"))
    real = ev.model.equilibrateMuscles
    calls = {"n": 0}

    def failing_once(state: osim.State) -> None:  # OpenSim's own error type for a failed equilibrium
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("MuscleCannotEquilibrate")
        real(state)

    ev.model.equilibrateMuscles = failing_once  # type: ignore[method-assign]
    strain, codes = ev.slice(0.0, np.array([0.0]), np.array([-10.0, 0.0, 10.0]), 0.0)
    assert codes.tolist() == [[0, 1, 0]] and np.isnan(strain[0, 1]).all() and np.isfinite(strain[0, 2]).all()
    assert math.degrees(ev.model.getCoordinateSet().get("ex_c").getValue(ev.state)) == pytest.approx(5.0)
