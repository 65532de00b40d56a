"""The built-in model (built in code, no external file), its agreement with the generic Thoracoscapular
model it takes its numbers from, patient scaling (and that it makes no artefacts), and the wrap check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.biomech import UPPER_ARM_LENGTH_M, ModelSpec, StrainEvaluator, builtin_model, scale_model
from controller.biomech.tendon_groups import DEFAULT_GROUPS
from controller.errors import BiomechError
from controller.maps import TENDONS

POSES = [(-60.0, 20.0, 30.0), (0.0, 60.0, 40.0), (30.0, 120.0, 90.0), (80.0, -12.0, 136.0)]
PE, SE = np.array([20.0, 60.0, 100.0]), np.array([10.0, 50.0, 90.0])


def test_builtin_model_has_the_cuff_and_the_glenohumeral_coordinates() -> None:
    model = builtin_model()
    model.initSystem()
    muscles = {model.getMuscles().get(i).getName() for i in range(model.getMuscles().getSize())}
    assert muscles == {m for g in DEFAULT_GROUPS.values() for m in g}
    coords = [model.getCoordinateSet().get(i).getName() for i in range(model.getCoordinateSet().getSize())]
    assert coords == ["plane_elv", "shoulder_elv", "axial_rot"]
    assert 0.2 < UPPER_ARM_LENGTH_M < 0.35


def test_builtin_model_reproduces_the_generic_model(tsm_model: Path) -> None:
    builtin, generic = StrainEvaluator(ModelSpec()), StrainEvaluator(ModelSpec(model=str(tsm_model)))
    for pose in POSES:
        for activation in (0.0, 0.5):
            assert np.allclose(
                builtin.muscle_strains(pose, activation), generic.muscle_strains(pose, activation), atol=1e-9
            )


# Patient scaling must not make artefacts (slack tendons, jumps between neighbouring poses) that the generic
# model does not have. Measured on the generic model, full reference grid (77,760 poses): the slackest tendon
# is teres minor at -0.42 % (AR -90, PE 24, SE 0); the largest steps between neighbouring 4-degree poses are
# 0.33 (SS), 4.9 (IS), 2.6 (SuS), 0.42 (TM) % strain, all where a path's wrap changes surface (the published
# maps have IS steps up to 4.8 % too). The anisotropically scaled BATON model, for contrast, goes to -14.8 %.
# Bounds: no tendon below -1 % (slack beyond the generic model's own, with margin), and no step larger than
# the generic model's largest on the same maps plus 0.25 % (uniform scaling keeps every ratio of lengths;
# what remains is the wrap solver's absolute tolerance at the poses where a wrap engages).
SLACKEST_PERCENT = -1.0
STEP_MARGIN_PERCENT = 0.25
AR_NEIGHBOURS = [-70.0, -66.0]  # two adjacent maps holding the generic model's largest infraspinatus steps


def _neighbour_steps(maps: np.ndarray) -> np.ndarray:
    """(n_ar, n_pe, n_se, n_tendons) -> (n_tendons,) largest |difference| between grid neighbours, percent."""
    return np.max([np.nanmax(np.abs(np.diff(maps, axis=a)), axis=(0, 1, 2)) for a in range(3)], axis=0)


@pytest.mark.parametrize(("length_m", "mass_kg"), [(0.15, 25.0), (0.30, 75.0), (0.50, 250.0)])
def test_patient_scaling_makes_no_slack_tendons_or_jumps(length_m: float, mass_kg: float) -> None:
    pe, se = np.arange(-20.0, 157.0, 4.0), np.arange(0.0, 141.0, 4.0)

    def maps(spec: ModelSpec) -> np.ndarray:
        ev = StrainEvaluator(spec)
        return np.stack([ev.slice(ar, pe, se, 0.0)[0] for ar in AR_NEIGHBOURS])

    generic = maps(ModelSpec())
    scaled = maps(ModelSpec(upper_arm_length_m=length_m, body_mass_kg=mass_kg))
    assert np.array_equal(np.isnan(scaled), np.isnan(generic))  # the same poses valid
    assert np.nanmin(scaled) >= SLACKEST_PERCENT
    assert np.all(_neighbour_steps(scaled) <= _neighbour_steps(generic) + STEP_MARGIN_PERCENT)


def test_uniform_scaling_keeps_strain_and_humerus_scaling_changes_it() -> None:
    base, _ = StrainEvaluator(ModelSpec()).slice(0.0, PE, SE, 0.0)
    uniform, _ = StrainEvaluator(ModelSpec(upper_arm_length_m=0.30, body_mass_kg=75.0)).slice(0.0, PE, SE, 0.0)
    humerus, _ = StrainEvaluator(ModelSpec(upper_arm_length_m=0.30, scaling="humerus")).slice(0.0, PE, SE, 0.0)
    assert np.median(np.abs(uniform - base)) < 1e-6  # strain is a ratio of lengths
    assert np.abs(humerus - base).max() > 0.05


def test_scaling_refuses_implausible_patients() -> None:
    for kwargs, message in (
        ({"upper_arm_length_m": 3.0, "body_mass_kg": None}, "not a length in 0.15..0.50 m"),
        ({"upper_arm_length_m": None, "body_mass_kg": float("nan")}, "not a body mass"),
        ({"upper_arm_length_m": 0.3, "body_mass_kg": None, "mode": "torso"}, "unknown scaling mode"),
    ):
        with pytest.raises(BiomechError, match=message):
            scale_model(builtin_model(), **kwargs)  # type: ignore[arg-type]


def test_wrap_check_finds_a_path_through_the_humeral_head_and_is_history_free() -> None:
    # measured: at [AR, PE, SE] = [-90, -20, 60] deg the Subscapularis_M path cuts 91 % of the radius deep
    # through the humeral-head sphere (the hybrid wrap fails to engage); at [0, 60, 40] every path wraps
    ev = StrainEvaluator(ModelSpec())
    checks = ev._wrap_check
    assert checks is not None and len(checks.surfaces) == 9
    depths = []
    for pose in [(-90.0, -20.0, 60.0), (0.0, 60.0, 40.0), (-90.0, -20.0, 60.0)]:
        ev.muscle_strains(pose, 0.0)
        depths.append(checks.depths(ev.state))
    worst = int(np.argmax(depths[0]))
    assert checks.surfaces[worst].muscle == "Subscapularis_M" and depths[0][worst] > 0.5
    assert np.all(depths[1] <= checks.tolerance) and np.array_equal(depths[0], depths[2])
    strain, codes = ev.slice(-90.0, np.array([-20.0]), np.array([60.0, 0.0]), 0.0)
    assert codes.tolist() == [[3, 0]] and np.isnan(strain[0, 0]).all() and np.isfinite(strain[0, 1]).all()


def test_wrap_floor_only_lengthens_paths_opensim_made_shorter_than_an_obstacle_allows() -> None:
    # the infraspinatus path over the scapular cylinder and the humeral-head ellipsoid must not be shorter than
    # over the cylinder alone (the ellipsoid is a closed obstacle); OpenSim 4.6 makes it shorter at many poses
    pe, se = np.arange(60.0, 121.0, 4.0), np.arange(0.0, 41.0, 4.0)
    floored = StrainEvaluator(ModelSpec())
    raw = StrainEvaluator(ModelSpec(wrap_floor=False))
    assert floored.describe()["wrap_floor"]["1"] == [
        "Supraspinatus_A", "Infraspinatus_I", "Infraspinatus_S", "Subscapularis_S", "Subscapularis_M", "Subscapularis_I"
    ]  # fmt: skip
    a, codes_a = floored.slice(-30.0, pe, se, 0.0)
    b, codes_b = raw.slice(-30.0, pe, se, 0.0)
    assert np.array_equal(codes_a, codes_b)
    assert np.all(a >= b - 1e-12)  # it never lowers a strain
    raised = a > b + 1e-6
    assert raised[..., TENDONS.index("infraspinatus")].sum() > 0.2 * raised[..., 0].size  # measured: most poses
    assert not raised[..., TENDONS.index("teres_minor")].any()  # one wrap surface: nothing to leave out
    # where it raised, OpenSim's own path over fewer surfaces is indeed the longer one
    j, k = np.argwhere(raised[..., TENDONS.index("infraspinatus")])[0]
    without = StrainEvaluator(ModelSpec(wrap_floor=False), _without_wrap=(1, ["Infraspinatus_I", "Infraspinatus_S"]))
    pose = (-30.0, float(pe[j]), float(se[k]))
    names = list(ModelSpec().groups.muscles)
    idx = [names.index("Infraspinatus_I"), names.index("Infraspinatus_S")]
    assert np.max(without._pose_values(pose, 0.0, idx) - raw._pose_values(pose, 0.0, idx)) > 0.0
