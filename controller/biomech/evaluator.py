"""StrainEvaluator: rotator-cuff tendon strain of an OpenSim model at shoulder poses, as OpenSim defines it.

At a pose alpha = [AR, PE, SE] (degrees, mapped to the model's coordinates, radians inside OpenSim) and a
muscle activation a (0..1, set on every grouped muscle; Millard muscles clamp it to their
minimum_activation), the evaluator sets the coordinates, calls Model.equilibrateMuscles (fibre and tendon
in force equilibrium, zero fibre velocity), then reads Muscle.getTendonStrain of every grouped muscle
((tendon length - slack length) / slack length), in percent, and combines them per tendon (TendonGroups).
Negative values are real OpenSim output: the path is shorter than slack + minimum fibre, the tendon is slack.

Every other coordinate stays at the model's default unless `other_coordinates` sets it (degrees for
rotational, m for translational coordinates). Constraints are re-assembled only when the new pose
violates one (the glenohumeral coordinates of the Thoracoscapular model are in no constraint; its
scapula is locked), which makes a pose about 4x cheaper than assembling every time.

A pose is invalid (recorded, never silently wrong) when OpenSim raises while equilibrating or
assembling (INVALID_EQUILIBRIUM), gives a non-finite strain (INVALID_NONFINITE), or a path passes
through a sphere or ellipsoid it should wrap over (INVALID_WRAP, controller.biomech.wrap_check; off
with ModelSpec.wrap_tolerance None).

Two ways to the same equilibrium (ModelSpec.equilibrium): "vectorised" (default) reads only the path lengths
from OpenSim per pose and solves every pose of a slice at once (controller.biomech.equilibrium, the same
Millard equilibrium, held to OpenSim's to 0.001 % strain by its tests), several times faster; "opensim" calls
Model.equilibrateMuscles per pose. Either way the wrap check reads each pose and computes once per slice.
A model with a muscle the vectorised solver does not cover (not a Millard2012EquilibriumMuscle, rigid
tendon, no activation dynamics) is evaluated the "opensim" way, and describe() says so.
muscle_strains() (one pose) always asks OpenSim.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import opensim as osim
from numpy.typing import NDArray

from controller.biomech.equilibrium import MillardEquilibrium, unsupported
from controller.biomech.model_builtin import builtin_model
from controller.biomech.options import DEFAULT_EQUILIBRIUM, EQUILIBRIUM_METHODS, Equilibrium
from controller.biomech.scaling import scale_model
from controller.biomech.tendon_groups import TendonGroups
from controller.biomech.wrap_check import DEFAULT_TOLERANCE, WrapCheck
from controller.biomech.wrap_floor import drop_wrap, variants
from controller.errors import BiomechError

BUILTIN = "built-in"
VALID, INVALID_EQUILIBRIUM, INVALID_NONFINITE, INVALID_WRAP = 0, 1, 2, 3
INVALID_REASONS = {
    INVALID_EQUILIBRIUM: "equilibrium or assembly failed",
    INVALID_NONFINITE: "non-finite strain",
    INVALID_WRAP: "a path passes through a wrap surface",
}

osim.Logger.setLevelString(os.environ.get("CUFFGUARD_OPENSIM_LOG", "error"))
osim.Logger.removeFileSink()  # no opensim.log in the caller's working directory


class CoordinateMap(NamedTuple):
    """Model coordinate names of AR, PE, SE (defaults: the Thoracoscapular model's)."""

    ar: str = "axial_rot"
    pe: str = "plane_elv"
    se: str = "shoulder_elv"


class ModelSpec(NamedTuple):
    """What to build in each process (picklable): model ("built-in" or a .osim path), coordinates, tendon
    groups, other coordinates' values (degrees / m), optional patient scaling (m, kg, mode), the wrap check's
    tolerance (None: off), how the muscle equilibrium is solved (EQUILIBRIUM_METHODS) and whether slice()
    applies the wrap floor (controller.biomech.wrap_floor)."""

    model: str = BUILTIN
    coordinates: CoordinateMap = CoordinateMap()
    groups: TendonGroups = TendonGroups.create()
    other_coordinates: tuple[tuple[str, float], ...] = ()
    upper_arm_length_m: float | None = None
    body_mass_kg: float | None = None
    scaling: str = "uniform"
    wrap_tolerance: float | None = DEFAULT_TOLERANCE
    equilibrium: Equilibrium = DEFAULT_EQUILIBRIUM
    wrap_floor: bool = True  # a path is never shorter than without one of its closed wrap surfaces (wrap_floor.py)


def load_model(spec: ModelSpec) -> osim.Model:
    """The model of spec, scaled if asked; BiomechError if the file is missing or not an OpenSim model."""
    if spec.model == BUILTIN:
        model = builtin_model()
    else:
        path = Path(spec.model)
        if not path.is_file():
            raise BiomechError(f"no model file at {path}; give a .osim file or --model {BUILTIN}")
        try:
            model = osim.Model(str(path))
        except RuntimeError as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise BiomechError(f"{path} cannot be read as an OpenSim model: {first}") from e
    if spec.upper_arm_length_m is not None or spec.body_mass_kg is not None:
        scale_model(model, spec.upper_arm_length_m, spec.body_mass_kg, spec.scaling)
    return model


class StrainEvaluator:
    """One model in one process. Constructing it validates the spec (BiomechError listing what exists)."""

    def __init__(self, spec: ModelSpec, _without_wrap: tuple[int, list[str]] | None = None) -> None:
        if spec.equilibrium not in EQUILIBRIUM_METHODS:
            raise BiomechError(f"unknown equilibrium {spec.equilibrium!r}; available: {list(EQUILIBRIUM_METHODS)}")
        self.spec = spec
        model = load_model(spec)
        if _without_wrap is not None:  # one of the wrap floor's models (see wrap_floor.py)
            drop_wrap(model, *_without_wrap)
        coords = model.getCoordinateSet()
        available = [coords.get(i).getName() for i in range(coords.getSize())]
        wanted = [*spec.coordinates, *(name for name, _ in spec.other_coordinates)]
        missing = [c for c in wanted if c not in available]
        if missing:
            raise BiomechError(f"coordinate(s) {missing} not in the model; its coordinates: {available}")
        both = [name for name, _ in spec.other_coordinates if name in spec.coordinates]
        if both:
            raise BiomechError(f"coordinate {both[0]!r} is mapped to AR, PE or SE; it cannot also be set")
        muscles = model.getMuscles()
        names = [muscles.get(i).getName() for i in range(muscles.getSize())]
        spec.groups.check_muscles(names)
        used = set(spec.groups.muscles)
        for i in range(muscles.getSize()):  # prescribed kinematics: other muscles cannot change these strains
            if muscles.get(i).getName() not in used:
                muscles.get(i).set_appliesForce(False)
        self.model = model
        self.state = self._fresh_state()
        for c in spec.coordinates:
            if coords.get(c).getLocked(self.state):
                raise BiomechError(f"coordinate {c!r} is locked in the model; unlock it to generate maps over it")
        self._coords = [coords.get(c) for c in spec.coordinates]  # AR, PE, SE
        self._muscles = [muscles.get(m) for m in spec.groups.muscles]
        tol = spec.wrap_tolerance
        self._wrap_check = None if tol is None else WrapCheck(self._muscles, tol, moving_coordinates=spec.coordinates)
        self._not_vectorised = unsupported(self._muscles) if spec.equilibrium == "vectorised" else []
        use = spec.equilibrium == "vectorised" and not self._not_vectorised
        self._equilibrium = MillardEquilibrium(self._muscles) if use else None
        # the wrap floor: per variant, a model without one closed wrap surface, and the grouped muscles it changes
        self._floors: list[tuple[int, StrainEvaluator, list[int]]] = []
        if spec.wrap_floor and _without_wrap is None:
            names = list(spec.groups.muscles)
            for k, changed in variants(model, names):
                floor = StrainEvaluator(spec._replace(wrap_tolerance=None), _without_wrap=(k, changed))
                self._floors.append((k, floor, [names.index(m) for m in changed]))

    def _fresh_state(self) -> osim.State:
        """A new initialised state with the other coordinates set (a locked one is unlocked, set, re-locked)."""
        state = self.model.initSystem()
        coords = self.model.getCoordinateSet()
        for name, value in self.spec.other_coordinates:
            c = coords.get(name)
            q = math.radians(value) if c.getMotionType() == osim.Coordinate.Rotational else value
            locked = c.getLocked(state)
            c.setLocked(state, False)
            c.setValue(state, q, False)
            c.setLocked(state, locked)
        self.model.assemble(state)
        for name, value in self.spec.other_coordinates:
            c = coords.get(name)
            q = math.radians(value) if c.getMotionType() == osim.Coordinate.Rotational else value
            if abs(c.getValue(state) - q) > 1e-6:
                got = (
                    math.degrees(c.getValue(state))
                    if c.getMotionType() == osim.Coordinate.Rotational
                    else c.getValue(state)
                )
                raise BiomechError(
                    f"coordinate {name!r} cannot be held at {value:g}: the model's constraints move it to {got:.4g}"
                    " (a coupled or locked coordinate)"
                )
        return state

    @property
    def tendons(self) -> tuple[str, ...]:
        return self.spec.groups.tendons

    def _set_pose(self, alpha_deg: tuple[float, float, float]) -> osim.State:
        """The state at alpha [AR, PE, SE] (degrees), realised to Position; RuntimeError if it cannot assemble."""
        s = self.state
        for c, value in zip(self._coords, alpha_deg, strict=True):
            c.setValue(s, math.radians(value), False)
        self.model.realizePosition(s)
        if s.getNQErr() and np.max(np.abs(s.getQErr().to_numpy())) > 1e-9:
            self.model.assemble(s)
            if self._wrap_check is not None:
                self._wrap_check.invalidate()  # assembly may move coordinates the grid does not
        return s

    def _pose_values(
        self, alpha_deg: tuple[float, float, float], activation: float, only: list[int] | None = None
    ) -> NDArray[np.float64]:
        """(n_muscles,) or (len(only),): what slice() collects per pose, of every grouped muscle or of those
        indices: path lengths in m (vectorised equilibrium) or tendon strains in percent (OpenSim's). Either
        rises with the path's length, so the wrap floor is their maximum."""
        if self._equilibrium is not None:
            s = self._set_pose(alpha_deg)
            muscles = self._muscles if only is None else [self._muscles[j] for j in only]
            return np.array([m.getLength(s) for m in muscles])
        strains = self.muscle_strains(alpha_deg, activation)
        return strains if only is None else strains[only]

    def muscle_strains(self, alpha_deg: tuple[float, float, float], activation: float) -> NDArray[np.float64]:
        """(n_muscles,) tendon strain in percent at alpha [AR, PE, SE] (degrees), OpenSim's own at the model's
        path (no wrap floor: slice() applies it). Raises RuntimeError (from OpenSim) when the pose cannot be
        equilibrated."""
        s = self._set_pose(alpha_deg)
        for m in self._muscles:
            m.setActivation(s, activation)
        self.model.equilibrateMuscles(s)
        self.model.realizePosition(s)
        return 100.0 * np.array([m.getTendonStrain(s) for m in self._muscles])

    def slice(
        self, ar_deg: float, pe_deg: NDArray[np.float64], se_deg: NDArray[np.float64], activation: float
    ) -> tuple[NDArray[np.float64], NDArray[np.int8]]:
        """One AR map: strain (n_pe, n_se, n_tendons) in percent (NaN where invalid) and the reason codes
        (n_pe, n_se) (VALID or an INVALID_* code, the first that applies in that order).

        Per pose, OpenSim gives the path lengths (vectorised) or the equilibrated strains (opensim), and the
        wrap check's inputs; the vectorised equilibrium and the wrap check's geometry then run once per slice."""
        return self.slice_levels(ar_deg, pe_deg, se_deg, (activation,))[0]

    def slice_levels(
        self, ar_deg: float, pe_deg: NDArray[np.float64], se_deg: NDArray[np.float64], activations: Sequence[float]
    ) -> list[tuple[NDArray[np.float64], NDArray[np.int8]]]:
        """slice() at each activation level. With the vectorised equilibrium the poses' path lengths and wrap
        checks are computed once for all levels (they do not depend on activation); OpenSim's equilibrium
        solves each level at each pose."""
        shape = (len(pe_deg), len(se_deg))
        if self._equilibrium is None:
            return [self._finish(*self._collect(ar_deg, pe_deg, se_deg, a), a, shape) for a in activations]
        lengths, codes, wrapped_badly = self._collect(ar_deg, pe_deg, se_deg, activations[0])
        return [self._finish(lengths, codes.copy(), wrapped_badly, a, shape) for a in activations]

    def _collect(
        self, ar_deg: float, pe_deg: NDArray[np.float64], se_deg: NDArray[np.float64], activation: float
    ) -> tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.intp]]:
        """The pose loop: values (n, n_muscles) (path lengths in m, or strains in % with OpenSim's equilibrium),
        with the wrap floor; codes (n,) with INVALID_EQUILIBRIUM where OpenSim raised; the poses whose paths
        pass through a wrap surface."""
        n = len(pe_deg) * len(se_deg)
        values = np.full((n, len(self._muscles)), np.nan)  # (n, n_muscles)
        codes = np.zeros(n, dtype=np.int8)
        readings, read = [], []  # the wrap check's inputs, and the poses they belong to
        check = self._wrap_check
        for i, (pe, se) in enumerate(itertools.product(pe_deg, se_deg)):
            alpha = (ar_deg, float(pe), float(se))
            try:
                values[i] = self._pose_values(alpha, activation)
            except RuntimeError:
                codes[i] = INVALID_EQUILIBRIUM
                self.state = self._fresh_state()  # a failed solve may leave the state unusable
                if check is not None:
                    check.invalidate()
                continue
            if check is not None:
                readings.append(check.read(self.state))
                read.append(i)
            for _, floor, changed in self._floors:
                try:
                    values[i, changed] = np.fmax(values[i, changed], floor._pose_values(alpha, activation, changed))
                except RuntimeError:  # a floor that cannot be computed lowers nothing
                    floor.state = floor._fresh_state()
        wrapped_badly = np.zeros(0, dtype=np.intp)
        if check is not None and readings:
            wrapped_badly = np.array(read, dtype=np.intp)[check.bad_of(readings)]
        return values, codes, wrapped_badly

    def _finish(
        self,
        values: NDArray[np.float64],
        codes: NDArray[np.int8],
        wrapped_badly: NDArray[np.intp],
        activation: float,
        shape: tuple[int, int],
    ) -> tuple[NDArray[np.float64], NDArray[np.int8]]:
        """Strain (n_pe, n_se, n_tendons) and codes (n_pe, n_se) of one level from _collect's output."""
        per_muscle = values
        if self._equilibrium is not None:
            ok = codes == VALID
            solved = self._equilibrium.solve(values[ok], activation)
            per_muscle = np.full(values.shape, np.nan)
            per_muscle[ok] = solved.strain_percent
            codes[np.flatnonzero(ok)[~solved.ok.all(axis=1)]] = INVALID_EQUILIBRIUM  # where OpenSim would raise
        codes[(codes == VALID) & ~np.all(np.isfinite(per_muscle), axis=1)] = INVALID_NONFINITE
        codes[wrapped_badly[codes[wrapped_badly] == VALID]] = INVALID_WRAP
        strain = np.full((len(codes), len(self.tendons)), np.nan)
        strain[codes == VALID] = self.spec.groups.combine_strains(per_muscle[codes == VALID])
        return strain.reshape(*shape, len(self.tendons)), codes.reshape(shape)

    def describe(self) -> Mapping[str, Any]:
        """Provenance for the maps' metadata."""
        return {
            "model": self.spec.model,
            "model_name": self.model.getName(),
            "coordinates": self.spec.coordinates._asdict(),
            "other_coordinates": dict(self.spec.other_coordinates),
            "tendon_groups": {t: list(m) for t, m in self.spec.groups.groups.items()},
            "combine": self.spec.groups.combine,
            "upper_arm_length_m": self.spec.upper_arm_length_m,
            "body_mass_kg": self.spec.body_mass_kg,
            "scaling": self.spec.scaling,
            "wrap_tolerance": self.spec.wrap_tolerance,
            "opensim_version": osim.GetVersion(),
            "equilibrium": self._equilibrium_label(),
            "wrap_floor": {  # wrap position left out -> the muscles whose path that changes
                str(k): [self.spec.groups.muscles[j] for j in changed] for k, _, changed in self._floors
            },
            "strain": "Muscle.getTendonStrain at the muscle equilibrium (see 'equilibrium'), percent",
        }

    def _equilibrium_label(self) -> str:
        if self._equilibrium is not None:
            return "vectorised (controller.biomech.equilibrium: OpenSim's Millard equilibrium on its path lengths)"
        if self._not_vectorised:
            return f"opensim (Model.equilibrateMuscles; not covered by the vectorised solver: {self._not_vectorised})"
        return "opensim (Model.equilibrateMuscles per pose)"
