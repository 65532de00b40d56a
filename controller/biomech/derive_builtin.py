"""Developer tool: derive the built-in model's numbers (builtin_params.py) from the generic Thoracoscapular model.

    python -m controller.biomech.derive_builtin [../shared/reference/tsm/ThoracoscapularShoulderModel.osim]
    ruff format controller/biomech/builtin_params.py

Not used at run time (the product ships builtin_params.py). It reads, with OpenSim, the generic (not
subject-scaled) Thoracoscapular Shoulder Model of A. Seth, M. Dong, R. Matias, S. Delp (Frontiers in
Neurorobotics, 2019; the file kept in opensim-org/opensim-core, Apache License 2.0; parameters from van der
Helm and Klein-Breteler), at its default clavicle and scapulothoracic pose (as assembled by OpenSim with its
AC constraint), and writes the numbers the built-in model needs: the scapula's fixed pose in the thorax, the
glenohumeral joint, the wrap surfaces the rotator-cuff paths use, and the rotator-cuff muscles (path points,
wraps, Millard properties). Lengths in m, angles in rad, forces in N, masses in kg.

Why this model and not the subject-scaled BATON model beside the reference maps: the published maps were
computed from the generic model (docs/biomech.md has the figures); the anisotropic scaling of the BATON model
makes slack tendons down to -15 % strain and steps of 5 % between neighbouring poses.
"""

from __future__ import annotations

import argparse
import pprint
from pathlib import Path
from typing import Any

import opensim as osim

from controller.biomech.tendon_groups import DEFAULT_GROUPS

_OUT = Path(__file__).with_name("builtin_params.py")
_DEFAULT_SOURCE = Path(__file__).resolve().parents[3] / "shared/reference/tsm/ThoracoscapularShoulderModel.osim"
_HEADER = '''"""Numbers of the built-in shoulder model (written by controller.biomech.derive_builtin; do not edit).

Source: the generic Thoracoscapular Shoulder Model, A. Seth, M. Dong, R. Matias, S. Delp, "Muscle contributions
to upper-extremity movement and work from a musculoskeletal model of the human shoulder", Frontiers in
Neurorobotics 2019 (parameters from van der Helm and Klein-Breteler); the file as kept in opensim-org/opensim-core
(OpenSim/Tests/shared/ThoracoscapularShoulderModel.osim), Apache License 2.0. The scapula is fixed at the model's
default clavicle and scapulothoracic pose. Lengths in m, angles in rad, forces in N, masses in kg, inertias in kg m^2.
"""

from typing import Any

'''


def _vec(v: Any) -> list[float]:
    return [float(v.get(i)) for i in range(v.size())]


def _wrap(obj: Any) -> dict[str, Any]:
    kind = obj.getConcreteClassName()
    out: dict[str, Any] = {
        "kind": kind,
        "xyz_body_rotation": _vec(obj.get_xyz_body_rotation()),
        "translation": _vec(obj.get_translation()),
        "quadrant": obj.get_quadrant(),
    }
    if kind == "WrapCylinder":
        cyl = osim.WrapCylinder.safeDownCast(obj)
        out.update(radius=cyl.get_radius(), length=cyl.get_length())
    elif kind == "WrapSphere":
        out.update(radius=osim.WrapSphere.safeDownCast(obj).get_radius())
    elif kind == "WrapEllipsoid":
        out.update(dimensions=_vec(osim.WrapEllipsoid.safeDownCast(obj).get_dimensions()))
    return out


def derive(model_path: Path) -> dict[str, Any]:
    model = osim.Model(str(model_path))
    state = model.initSystem()
    bodies = model.getBodySet()
    thorax, scapula, humerus = (bodies.get(n) for n in ("thorax", "scapula", "humerus"))
    X = scapula.findTransformBetween(state, thorax)  # scapula frame in thorax frame
    R, p = X.R(), X.p()
    gh = osim.CustomJoint.safeDownCast(model.getJointSet().get("GlenoHumeral"))
    st = gh.getSpatialTransform()
    axes = [_vec(st.getTransformAxis(i).getAxis()) for i in range(3)]
    coords = [str(st.getTransformAxis(i).get_coordinates(0)) for i in range(3)]
    ranges = {
        c: [model.getCoordinateSet().get(c).getRangeMin(), model.getCoordinateSet().get(c).getRangeMax()]
        for c in coords
    }
    for k in range(2):  # the built-in model's GH joint takes translations only
        if any(abs(x) > 1e-12 for x in _vec(gh.get_frames(k).get_orientation())):
            raise SystemExit(f"{model_path}: GlenoHumeral frame {k} has an orientation; the built-in model needs none")
    elbow = model.getJointSet().get("elbow")
    wrap_used: set[str] = set()
    muscles: dict[str, Any] = {}
    for name in sorted({m for group in DEFAULT_GROUPS.values() for m in group}):
        mu = osim.Millard2012EquilibriumMuscle.safeDownCast(model.getMuscles().get(name))
        path = osim.GeometryPath.safeDownCast(mu.getPath())
        pts = path.getPathPointSet()
        wraps = [path.getWrapSet().get(i).getWrapObjectName() for i in range(path.getWrapSet().getSize())]
        wrap_used.update(wraps)
        muscles[name] = {
            "points": [
                (pts.get(i).getParentFrame().getName(), _vec(osim.PathPoint.safeDownCast(pts.get(i)).get_location()))
                for i in range(pts.getSize())
            ],
            "wraps": wraps,
            "max_isometric_force": mu.get_max_isometric_force(),
            "optimal_fiber_length": mu.get_optimal_fiber_length(),
            "tendon_slack_length": mu.get_tendon_slack_length(),
            "pennation_angle_at_optimal": mu.get_pennation_angle_at_optimal(),
            "max_contraction_velocity": mu.get_max_contraction_velocity(),
            "activation_time_constant": mu.get_activation_time_constant(),
            "deactivation_time_constant": mu.get_deactivation_time_constant(),
            "minimum_activation": mu.get_minimum_activation(),
            "fiber_damping": mu.get_fiber_damping(),
            "active_force_length_minimum_value": mu.get_ActiveForceLengthCurve().get_minimum_value(),
        }
    wraps_by_body = {}
    for body in (thorax, scapula, humerus):
        objs = body.getWrapObjectSet()
        found = {objs.get(i).getName(): _wrap(objs.get(i)) for i in range(objs.getSize())}
        wraps_by_body[body.getName()] = {k: v for k, v in found.items() if k in wrap_used}
    return {
        "BODIES": {
            b.getName(): {
                "mass": b.getMass(),
                "mass_center": _vec(b.getMassCenter()),
                "inertia": [b.getInertia().getMoments().get(i) for i in range(3)],
            }
            for b in (thorax, scapula, humerus)
        },
        "R_THORAX_SCAPULA": [[R.get(i, j) for j in range(3)] for i in range(3)],
        "P_THORAX_SCAPULA": _vec(p),
        "GH_IN_SCAPULA": _vec(gh.get_frames(0).get_translation()),
        "GH_IN_HUMERUS": _vec(gh.get_frames(1).get_translation()),
        "GH_AXES": axes,
        "GH_COORDINATES": coords,
        "GH_RANGES": ranges,
        "GH_DEFAULTS": {c: model.getCoordinateSet().get(c).getDefaultValue() for c in coords},
        "ELBOW_IN_HUMERUS": _vec(elbow.get_frames(0).get_translation()),
        "WRAPS": wraps_by_body,
        "MUSCLES": muscles,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model", type=Path, nargs="?", default=_DEFAULT_SOURCE, help="default: %(default)s")
    args = parser.parse_args()
    osim.Logger.setLevelString("error")
    numbers = derive(args.model)
    body = "".join(f"{k}: Any = {pprint.pformat(v, width=116, sort_dicts=True)}\n\n" for k, v in numbers.items())
    _OUT.write_text(_HEADER + body.rstrip() + "\n")
    print(f"wrote {_OUT}; run `ruff format` on it")


if __name__ == "__main__":
    main()
