"""The generation pipeline and the CLI on small grids of the built-in model: files, levels, resume after
an interruption, and bad inputs that give one clear error and leave nothing behind."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

import controller.biomech.evaluator as evaluator_mod
from app.cli import main
from controller.biomech import GenerationRequest, ModelSpec, generate, parse_activations, parse_axis
from controller.biomech.checkpoint import Checkpoint
from controller.biomech.evaluator import CoordinateMap, StrainEvaluator
from controller.biomech.tendon_groups import DEFAULT_GROUPS, TendonGroups
from controller.errors import BiomechError
from controller.maps import TENDONS, StrainMapSet

AR, PE, SE = parse_axis("ar", "-10:10:10"), parse_axis("pe", "20:28:4"), parse_axis("se", "30:34:4")


def test_cli_generates_a_small_grid_with_two_workers_and_two_levels(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "maps.npz"
    argv = ["maps", "generate", "--model", "built-in", "--out", str(out), "--ar", "-10:10:10", "--pe", "20:28:4"]
    argv += ["--se", "30:34:4", "--activation", "0,0.2", "--workers", "2", "--quiet"]
    assert main(argv) == 0
    assert os.listdir(tmp_path) == ["maps.npz"]  # no checkpoint left
    levels = StrainMapSet.load_levels(out)
    assert [s.meta.activation for s in levels] == [0.0, 0.2]
    low, high = levels
    assert low.strain.shape == (3, 3, 2, 4) and low.tendons == TENDONS and low.meta.source == "opensim"
    assert np.all(high.strain[high.valid] > low.strain[high.valid])  # activation stretches every tendon
    with pytest.raises(Exception, match="several activation levels"):
        StrainMapSet.load(out)
    assert StrainMapSet.load(out, activation=0.2).meta.activation == 0.2
    one = generate(GenerationRequest(ModelSpec(), AR, PE, SE, (0.2,)), tmp_path / "one.npz", progress=False)[0]
    assert np.allclose(one.strain, high.strain, atol=1e-12)  # processes and in-process agree
    capsys.readouterr()
    assert main(["maps", "info", str(out)]) == 0
    assert "activation 0.2" in capsys.readouterr().out
    assert main(["maps", "compare", str(out), str(tmp_path / "one.npz"), "--activation", "0.2"]) == 0
    assert "median 0.000" in capsys.readouterr().out


def test_an_interrupted_run_leaves_no_output_and_resumes_without_redoing_slices(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "maps.npz"
    request = GenerationRequest(ModelSpec(), AR, PE, SE)
    calls: list[float] = []
    real_slice = StrainEvaluator.slice_levels  # one AR map, all its levels

    def interrupted(self: StrainEvaluator, ar: float, *args: object) -> object:
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(ar)
        return real_slice(self, ar, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(StrainEvaluator, "slice_levels", interrupted)
    with pytest.raises(KeyboardInterrupt):
        generate(request, out, progress=False)
    assert not out.exists() and Checkpoint.path_for(out).is_file()
    calls.clear()
    monkeypatch.setattr(
        StrainEvaluator, "slice_levels", lambda self, ar, *a: calls.append(ar) or real_slice(self, ar, *a)
    )
    maps = generate(request, out, progress=False)[0]
    assert calls == [10.0]  # only the slice not finished before the interruption
    assert sorted(os.listdir(tmp_path)) == ["maps.npz"]
    monkeypatch.undo()
    fresh = generate(request, tmp_path / "fresh.npz", progress=False)[0]
    assert np.array_equal(fresh.strain, maps.strain)


def test_a_checkpoint_of_another_request_is_not_used(tmp_path: Path) -> None:
    out = tmp_path / "maps.npz"
    other = Checkpoint(Checkpoint.path_for(out), "another-request", (1, 3, 3, 2, 4))
    other.done[:] = True
    other.save()
    maps = generate(GenerationRequest(ModelSpec(), AR, PE, SE), out, progress=False)[0]
    assert np.all(maps.strain > -50) and np.all(np.isfinite(maps.strain))
    assert not Checkpoint.path_for(out).exists()


def test_a_checkpoint_of_an_edited_model_file_is_not_used(tmp_path: Path, tsm_model: Path) -> None:
    # the request names the same file, but the file changed: its finished slices must not be resumed
    model = tmp_path / "model.osim"
    model.write_bytes(tsm_model.read_bytes())
    request = GenerationRequest(ModelSpec(model=str(model)), AR, PE, SE)
    before = request.key()
    model.write_bytes(tsm_model.read_bytes() + b"\n")
    assert request.key() != before


def test_cli_carries_a_model_whose_coordinates_and_muscles_are_named_otherwise(tmp_path: Path, tsm_model: Path) -> None:
    # a copy of the generic model with its glenohumeral coordinates and cuff muscles renamed (as another
    # lab's model would be): --coordinates and --groups must give the same maps as the original names
    renames = {"axial_rot": "gh_rotation", "plane_elv": "gh_plane", "shoulder_elv": "gh_elevation"}
    renames |= {m: f"cuff_{k}" for k, m in enumerate(m for g in DEFAULT_GROUPS.values() for m in g)}
    text = tsm_model.read_text()
    for old, new in renames.items():
        text = re.sub(rf"\b{old}\b", new, text)
    renamed = tmp_path / "renamed.osim"
    renamed.write_text(text)
    groups = tmp_path / "groups.json"
    groups.write_text(json.dumps({t: [renames[m] for m in ms] for t, ms in DEFAULT_GROUPS.items()}))
    grid = ["--ar", "-10:10:10", "--pe", "20:28:4", "--se", "30:34:4", "--quiet"]
    argv = ["maps", "generate", "--model", str(renamed), "--out", str(tmp_path / "renamed.npz"), *grid]
    assert main([*argv, "--coordinates", "gh_rotation,gh_plane,gh_elevation", "--groups", str(groups)]) == 0
    assert main(["maps", "generate", "--model", str(tsm_model), "--out", str(tmp_path / "original.npz"), *grid]) == 0
    a, b = StrainMapSet.load(tmp_path / "renamed.npz"), StrainMapSet.load(tmp_path / "original.npz")
    assert a.strain.shape == (3, 3, 2, 4) and np.array_equal(a.valid, b.valid)
    assert np.allclose(a.strain[a.valid], b.strain[b.valid], atol=1e-12)
    assert a.meta.details["coordinates"] == {"ar": "gh_rotation", "pe": "gh_plane", "se": "gh_elevation"}


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            ModelSpec(coordinates=CoordinateMap(ar="humerus_rotation")),
            r"\['humerus_rotation'\] not in the model; its coordinates: \['plane_elv', 'shoulder_elv', 'axial_rot'\]",
        ),
        (
            ModelSpec(groups=TendonGroups.create({"supraspinatus": ["Deltoid"]})),
            r"\['Deltoid'\] not in the model; its muscles: \['Infraspinatus_I'",
        ),
    ],
)
def test_bad_model_requests_name_what_exists(tmp_path: Path, spec: ModelSpec, message: str) -> None:
    with pytest.raises(BiomechError, match=message):
        generate(GenerationRequest(spec, AR, PE, SE), tmp_path / "maps.npz", progress=False)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--activation", "nan"], "NaN and infinities are refused"),
        (["--activation", "0.2,1.5"], "not a number in 0..1"),
        (["--ar", "0:10:3"], "not a multiple of STEP"),
        (["--pe", "20:28"], "expected START:STOP:STEP"),
        (["--model", "MISSING"], "no model file at"),
        (["--model", "NOTOSIM"], "cannot be read as an OpenSim model"),
    ],
)
def test_cli_bad_inputs_exit_2_with_one_line_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    (tmp_path / "text.osim").write_text("this is not an OpenSim model")
    subs = {"MISSING": str(tmp_path / "absent.osim"), "NOTOSIM": str(tmp_path / "text.osim")}
    argv = [subs.get(a, a) for a in argv]
    base = ["maps", "generate", "--model", "built-in", "--out", str(tmp_path / "m.npz"), "--quiet"]
    base += ["--ar", "0:4:4", "--pe", "20:24:4", "--se", "30:34:4"]
    assert main(base + argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert sorted(os.listdir(tmp_path)) == ["text.osim"]


def test_parsers_and_unsupported_conditions() -> None:
    assert parse_axis("ar", "-90:90:4").tolist() == list(range(-90, 91, 4))
    assert parse_activations("0.5,0,0.25") == (0.0, 0.25, 0.5)
    for bad in ("0,0", "", "x"):
        with pytest.raises(BiomechError):
            parse_activations(bad)
    with pytest.raises(BiomechError, match="only quasi-static"):
        generate(GenerationRequest(ModelSpec(), AR, PE, SE, speed_deg_s=30.0), Path("unused.npz"))
    with pytest.raises(BiomechError, match="only load 0"):
        generate(GenerationRequest(ModelSpec(), AR, PE, SE, load_n=20.0), Path("unused.npz"))
    with pytest.raises(BiomechError, match="unknown combine"):
        TendonGroups.create(combine="median")
    assert evaluator_mod.INVALID_REASONS


def test_coordinate_speed_does_not_change_opensim_tendon_strain() -> None:
    """Why speed is refused: OpenSim's fibre equilibrium, even asked to solve for velocity, leaves the
    elastic-tendon Millard muscles at zero fibre velocity and the same tendon strain at any coordinate speed.
    If a future OpenSim makes speed matter, this fails: then speed-dependent maps are worth computing."""
    import math

    import opensim as osim

    ev = StrainEvaluator(ModelSpec())
    s = ev.state
    muscles = [osim.Millard2012EquilibriumMuscle.safeDownCast(m) for m in ev._muscles]
    strains = []
    for se_speed_deg_s in (0.0, 90.0, -90.0):
        for c, value in zip(ev._coords, (-70.0, 130.0, 10.0), strict=True):
            c.setValue(s, math.radians(value), False)
            c.setSpeedValue(s, 0.0)
        ev._coords[2].setSpeedValue(s, math.radians(se_speed_deg_s))
        for m in muscles:
            m.setActivation(s, 0.0)
        ev.model.equilibrateMuscles(s)
        for m in muscles:
            m.computeFiberEquilibrium(s, True)
        ev.model.realizeVelocity(s)
        if se_speed_deg_s:
            assert any(abs(m.getLengtheningSpeed(s)) > 1e-3 for m in muscles)  # the paths do move
        strains.append([m.getTendonStrain(s) for m in muscles])
    assert np.allclose(strains[0], strains[1], atol=1e-9) and np.allclose(strains[0], strains[2], atol=1e-9)


def test_levels_share_one_pose_loop_and_equal_separate_slices(monkeypatch: pytest.MonkeyPatch) -> None:
    # with the vectorised equilibrium the paths do not depend on activation: one OpenSim pass for every level
    ev = StrainEvaluator(ModelSpec())
    separate = [ev.slice(10.0, PE, SE, a) for a in (0.0, 0.2, 0.6)]
    visits: list[tuple[float, float, float]] = []
    real = StrainEvaluator._pose_values
    monkeypatch.setattr(
        StrainEvaluator, "_pose_values", lambda self, alpha, *a: visits.append(alpha) or real(self, alpha, *a)
    )
    together = ev.slice_levels(10.0, PE, SE, (0.0, 0.2, 0.6))
    assert len(visits) == len(PE) * len(SE) * (1 + len(ev._floors))  # once per pose (and floor)
    for (s1, c1), (s2, c2) in zip(separate, together, strict=True):
        assert np.array_equal(c1, c2) and np.array_equal(s1, s2, equal_nan=True)
