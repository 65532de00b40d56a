"""Patient scaling: the model to the patient's upper-arm length, the humerus mass to the body mass.

The length factor is s = upper_arm_length_m / the model's upper-arm length (glenohumeral centre to the
elbow joint centre, m). OpenSim's Model.scale applies it (joint frames, muscle attachments, wrap
surfaces) and rescales each muscle's optimal fibre and tendon slack length by its path-length change at
the default pose, as OpenSim's ScaleTool does. Two modes (SCALING_MODES):
- "uniform" (default): every body by s (geometric similarity: one measure, the whole shoulder). Strain is
  a ratio of lengths, so the strain maps do not change (measured: differences ~1e-12 %); the patient's
  maps differ from the model's only through what else is patient-specific (activation, other coordinates).
- "humerus": the humerus alone by s. This moves the cuff insertions and the humeral-head wrap surfaces
  relative to a scapula of unchanged size; measured on the built-in model at 0.30 m (s = 1.22), maxima of
  several percent strain change at a few poses, so use it only with a reason to think the torso did not
  scale with the arm.
The humerus mass becomes 2.71 % of body mass (upper arm, de Leva 1996). With the arm's weight carried
by the brace and kinematically prescribed poses, mass does not change these strain maps; it is kept
for the model's consistency and for later loaded conditions.
"""

from __future__ import annotations

import numpy as np
import opensim as osim

from controller import body_size
from controller.biomech.model_builtin import BUILTIN_NAME, UPPER_ARM_LENGTH_M
from controller.errors import BiomechError

HUMERUS = "humerus"
SCALING_MODES = ("uniform", "humerus")
UPPER_ARM_MASS_FRACTION = 0.0271  # de Leva (1996), J Biomech 29(9):1223-1230, male upper arm


def upper_arm_length(model: osim.Model) -> float:
    """The model's upper-arm length in m: the humerus frame origin to the joint it is the parent of."""
    if model.getName() == "" or model.getName() == BUILTIN_NAME:
        return UPPER_ARM_LENGTH_M
    joints = model.getJointSet()
    for i in range(joints.getSize()):
        j = joints.get(i)
        if j.getParentFrame().findBaseFrame().getName() == HUMERUS:
            p = j.get_frames(0).get_translation() if j.get_frames(0).getName().endswith("offset") else None
            if p is not None:
                return float(np.linalg.norm([p.get(k) for k in range(3)]))
    raise BiomechError(f"cannot find the upper-arm length of {model.getName()!r}: no joint below {HUMERUS!r}")


def scale_model(
    model: osim.Model, upper_arm_length_m: float | None, body_mass_kg: float | None, mode: str = "uniform"
) -> float:
    """Scale `model` in place (see the module docstring); returns the length factor s (1 if not given).

    upper_arm_length_m and body_mass_kg within controller.body_size's bounds, mode in SCALING_MODES;
    BiomechError otherwise.
    """
    if mode not in SCALING_MODES:
        raise BiomechError(f"unknown scaling mode {mode!r}; available: {list(SCALING_MODES)}")
    bodies = model.getBodySet()
    if not bodies.contains(HUMERUS):
        names = [bodies.get(i).getName() for i in range(bodies.getSize())]
        raise BiomechError(f"the model has no body {HUMERUS!r} to scale; its bodies: {names}")
    factor = 1.0
    if upper_arm_length_m is not None:
        if not body_size.within(upper_arm_length_m, body_size.UPPER_ARM_LENGTH_M):
            lo, hi = body_size.UPPER_ARM_LENGTH_M
            raise BiomechError(f"upper_arm_length_m {upper_arm_length_m!r} is not a length in {lo:.2f}..{hi:.2f} m")
        factor = upper_arm_length_m / upper_arm_length(model)
    if body_mass_kg is not None and not body_size.within(body_mass_kg, body_size.BODY_MASS_KG):
        lo, hi = body_size.BODY_MASS_KG
        raise BiomechError(f"body_mass_kg {body_mass_kg!r} is not a body mass in {lo:g}..{hi:g} kg")
    state = model.initSystem()
    if factor != 1.0:
        scales = osim.ScaleSet()
        names = [bodies.get(i).getName() for i in range(bodies.getSize())] if mode == "uniform" else [HUMERUS]
        for name in names:
            scale = osim.Scale()
            scale.setSegmentName(name)
            scale.setScaleFactors(osim.Vec3(factor))
            scale.setApply(True)
            scales.cloneAndAppend(scale)
        if not model.scale(state, scales, True, -1.0):
            raise BiomechError("OpenSim could not scale the model")
    if body_mass_kg is not None:
        bodies.get(HUMERUS).setMass(UPPER_ARM_MASS_FRACTION * body_mass_kg)
    model.finalizeConnections()
    return factor
