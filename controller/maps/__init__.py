"""Strain maps: strain[ar, pe, se, tendon] in percent on a uniform grid of shoulder poses in degrees.

Modules:
    tendons          Tendon (a Literal) and TENDONS: the tendon names
    strain_map_set   StrainMapSet: the validated, immutable set; trilinear strain at any pose; save_levels
    meta             StrainMapMeta: the conditions a set was computed for (model, activation, speed, load)
    file             the one versioned, atomic file format (container only)
    baton            import of the TU Delft (BATON) reference layout

Import the public names from here (controller.maps), not from the modules.
"""

from controller.maps.baton import BATON_FILES, BATON_MODEL
from controller.maps.meta import StrainMapMeta
from controller.maps.strain_map_set import StrainMapSet, save_levels
from controller.maps.tendons import TENDONS, Tendon

__all__ = ["BATON_FILES", "BATON_MODEL", "TENDONS", "StrainMapMeta", "StrainMapSet", "Tendon", "save_levels"]
