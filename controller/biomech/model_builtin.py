"""The built-in shoulder model: an OpenSim model built in code from the numbers in builtin_params.py.

Thorax (welded to ground), scapula (welded to the thorax at the source model's default clavicle and
scapulothoracic pose), humerus (the glenohumeral CustomJoint: plane_elv, shoulder_elv,
axial_rot, radians in the model, its rotation axes as in the source), and the eight rotator-cuff muscles
(Millard2012EquilibriumMuscle, elastic tendons) with their path points and wrap surfaces.
Parameters: the generic Thoracoscapular Shoulder Model of A. Seth, M. Dong, R. Matias, S. Delp (Frontiers
in Neurorobotics 2019; the file in opensim-org/opensim-core, Apache License 2.0; see builtin_params.py).

What it leaves out, and why it does not change the cuff's strain: the other muscles (a prescribed pose
fixes every path length, so other muscles do not change these), the clavicle and the scapulothoracic
joint (the scapula is a fixed frame here, at the source's default pose: the published maps were computed with
the scapula there), the forearm and hand (distal to the
glenohumeral joint), meshes (visual only).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import opensim as osim
from scipy.spatial.transform import Rotation

from controller.biomech import builtin_params as P

BUILTIN_NAME = "cuffguard-builtin-shoulder-v2"  # OpenSim component names allow no spaces or slashes
BUILTIN_LABEL = "cuffguard built-in shoulder v2 (rotator cuff; numbers from the generic Thoracoscapular Shoulder Model)"
# Upper-arm length of the built-in model in m: glenohumeral centre to the elbow joint centre (source model).
UPPER_ARM_LENGTH_M = float(np.linalg.norm(np.subtract(P.ELBOW_IN_HUMERUS, P.GH_IN_HUMERUS)))
BODY_MASS_KG = float(sum(b["mass"] for b in P.BODIES.values()))  # mass of the modelled segments, kg


def _v(x: Any) -> osim.Vec3:
    return osim.Vec3(*(float(c) for c in x))


def _body(name: str) -> osim.Body:
    b = P.BODIES[name]
    return osim.Body(name, b["mass"], _v(b["mass_center"]), osim.Inertia(*b["inertia"]))


def _wrap(name: str, spec: dict[str, Any]) -> osim.WrapObject:
    kind = spec["kind"]
    if kind == "WrapSphere":
        w = osim.WrapSphere()
        w.set_radius(spec["radius"])
    elif kind == "WrapCylinder":
        w = osim.WrapCylinder()
        w.set_radius(spec["radius"])
        w.set_length(spec["length"])
    elif kind == "WrapEllipsoid":
        w = osim.WrapEllipsoid()
        w.set_dimensions(_v(spec["dimensions"]))
    else:
        raise ValueError(f"unknown wrap kind {kind}")
    w.setName(name)
    w.set_translation(_v(spec["translation"]))
    w.set_xyz_body_rotation(_v(spec["xyz_body_rotation"]))
    w.set_quadrant(spec["quadrant"])
    return w


def _gh_joint(scapula: osim.Body, humerus: osim.Body) -> osim.CustomJoint:
    st = osim.SpatialTransform()
    for i, (coord, axis) in enumerate(zip(P.GH_COORDINATES, P.GH_AXES, strict=True)):
        ta = st.updTransformAxis(i)
        ta.setCoordinateNames(osim.ArrayStr(coord, 1))
        ta.setAxis(_v(axis))
        ta.set_function(osim.LinearFunction(1.0, 0.0))  # copies; setFunction(temp) crashes (Python frees it)
    # translation axes 3..5 keep their default (no coordinate: zero); giving them a Constant crashes OpenSim 4.6
    zero = osim.Vec3(0.0)
    joint = osim.CustomJoint("GlenoHumeral", scapula, _v(P.GH_IN_SCAPULA), zero, humerus, _v(P.GH_IN_HUMERUS), zero, st)
    for i in range(joint.numCoordinates()):
        c = joint.upd_coordinates(i)
        lo, hi = P.GH_RANGES[c.getName()]
        c.setRangeMin(lo)
        c.setRangeMax(hi)
        c.setDefaultValue(P.GH_DEFAULTS[c.getName()])
    return joint


def _muscle(name: str, spec: dict[str, Any], bodies: dict[str, osim.Body], wraps: dict[str, Any]) -> osim.Muscle:
    m = osim.Millard2012EquilibriumMuscle(
        name,
        spec["max_isometric_force"],
        spec["optimal_fiber_length"],
        spec["tendon_slack_length"],
        spec["pennation_angle_at_optimal"],
    )
    for k, (body, location) in enumerate(spec["points"]):
        m.addNewPathPoint(f"{name}-P{k + 1}", bodies[body], _v(location))
    path = m.updGeometryPath()
    for k, w in enumerate(spec["wraps"]):
        path.addPathWrap(wraps[w])
        path.updWrapSet().get(k).setName(f"pathwrap_{w}")
    m.set_max_contraction_velocity(spec["max_contraction_velocity"])
    m.set_activation_time_constant(spec["activation_time_constant"])
    m.set_deactivation_time_constant(spec["deactivation_time_constant"])
    m.set_minimum_activation(spec["minimum_activation"])
    m.set_fiber_damping(spec["fiber_damping"])
    m.set_ignore_tendon_compliance(False)
    m.upd_ActiveForceLengthCurve().set_minimum_value(spec["active_force_length_minimum_value"])
    return m


def builtin_model() -> osim.Model:
    """A fresh built-in model (not yet initialised: call initSystem())."""
    model = osim.Model()
    model.setName(BUILTIN_NAME)
    bodies = {name: _body(name) for name in ("thorax", "scapula", "humerus")}
    for b in bodies.values():
        model.addBody(b)
    zero = osim.Vec3(0.0)
    model.addJoint(osim.WeldJoint("ground_thorax", model.getGround(), zero, zero, bodies["thorax"], zero, zero))
    xyz = Rotation.from_matrix(np.array(P.R_THORAX_SCAPULA)).as_euler("XYZ")  # body-fixed x-y-z, rad
    model.addJoint(
        osim.WeldJoint(
            "thorax_scapula", bodies["thorax"], _v(P.P_THORAX_SCAPULA), _v(xyz), bodies["scapula"], zero, zero
        )
    )
    model.addJoint(_gh_joint(bodies["scapula"], bodies["humerus"]))
    wraps: dict[str, Any] = {}
    for body, objs in P.WRAPS.items():
        for name, spec in objs.items():
            wraps[name] = _wrap(name, spec)
            bodies[body].addWrapObject(wraps[name])
    for name, spec in P.MUSCLES.items():
        model.addForce(_muscle(name, spec, bodies, wraps))
    model.finalizeConnections()
    return model
