"""The safe reference: for a shoulder pose, the nearest safe pose outside every zone, inside the range of motion.

Modules:
    range_of_motion   RangeOfMotion: the allowed (low, high) degrees of AR, PE and SE
    map_safe_set      MapSafeSet: one map's safe set (range-of-motion box minus its ellipses), nearest point
    field             SafetyField: per tick, the reference over the two maps adjacent in AR, keeping a side

Import the public names from here (controller.safety), not from the modules.
"""

from controller.safety.field import MapReference, SafetyField, SafetyReference
from controller.safety.map_safe_set import MapSafeSet
from controller.safety.range_of_motion import RangeOfMotion

__all__ = ["MapReference", "MapSafeSet", "RangeOfMotion", "SafetyField", "SafetyReference"]
