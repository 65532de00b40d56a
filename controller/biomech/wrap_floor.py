"""The wrap floor: a path over several wrap surfaces is never shorter than the same path without one of them.

A closed wrap surface (quadrant "all": the path may not pass through it from any side) is an obstacle, and
adding an obstacle can only lengthen the shortest path between two attachments. OpenSim 4.6's iteration over
several wrap surfaces does not always find that path: measured on the built-in (generic Thoracoscapular) model,
full reference grid, the infraspinatus path over the scapular cylinder and the humeral-head ellipsoid comes out
up to 3.4 mm SHORTER than the same path over the cylinder alone, at most poses where both engage. Those paths
are too short, so the tendon strain there is too low: the maps under-call risk where the published maps (from
the same model) do not. The floor takes, per muscle, the longer of the two: the path over all its surfaces,
and the path without the closed surface left out (tendon strain rises with path length, so it is the larger
strain too). It can only raise a strain, and only where OpenSim's path is shorter than a path OpenSim also
computes. Surfaces with a quadrant restriction (e.g. the scapular cylinders, "-y") are one-sided guides, not
obstacles, and are never left out.

Contract: `variants(model, muscle_names)` -> for each wrap position k, the muscles whose path has at least two
wrap surfaces and a closed one at position k: [(k, [muscle names])]. `drop_wrap(model, k, muscle_names)` removes
wrap k from those muscles' paths (call before initSystem). The evaluator (controller.biomech.evaluator) builds
one model per variant and takes, per grouped muscle, the maximum over the variants.
"""

from __future__ import annotations

from collections.abc import Sequence

import opensim as osim


def _wrap_objects(muscle: osim.Muscle) -> list[osim.WrapObject]:
    wraps = muscle.getGeometryPath().getWrapSet()
    return [wraps.get(i).getWrapObject() for i in range(wraps.getSize())]


def variants(model: osim.Model, muscle_names: Sequence[str]) -> list[tuple[int, list[str]]]:
    """[(wrap position k, muscles that lose their closed wrap surface k)] over the grouped muscles."""
    by_position: dict[int, list[str]] = {}
    for name in muscle_names:
        objects = _wrap_objects(model.getMuscles().get(name))
        if len(objects) < 2:
            continue  # one surface: without it the path is a straight line, and the wrap check covers that
        for k, obj in enumerate(objects):
            if obj.get_quadrant() == "all":
                by_position.setdefault(k, []).append(name)
    return sorted(by_position.items())


def drop_wrap(model: osim.Model, k: int, muscle_names: Sequence[str]) -> None:
    """Remove path wrap k from each named muscle's path (before initSystem)."""
    for name in muscle_names:
        model.updMuscles().get(name).updGeometryPath().updWrapSet().remove(k)
