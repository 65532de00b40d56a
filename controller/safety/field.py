"""SafetyField: the safe reference shoulder angles for the current pose, every control tick.

Contract (alpha = [AR, PE, SE] in degrees):
- The two maps adjacent in AR are found for the reference AR (the actual AR clipped to the range of motion;
  beyond the grid the end map is used with full weight).
- On each of them, the map's safe point is the nearest point of that map's safe set S = (range-of-motion box
  in PE, SE) minus (the union of its open ellipses). If [PE, SE] is in S, it is the point itself. This goes
  beyond the thesis, which projects onto the one ellipse the point is in: where ellipses overlap, or an
  ellipse reaches past the range of motion, the thesis's point can be unsafe; ours never is.
- The reference [PE, SE] is the linear interpolation of the two safe points by AR (thesis, Fig. 6); AR_ref
  is the clipped AR. `unsafe` is true when the pose is inside a zone on either adjacent map that has weight,
  or outside the range of motion.

Continuity. The nearest boundary point of a zone jumps where the pose crosses the zone's medial axis (the
segment of the major axis between the evolute's cusps). The field avoids that jump by keeping the side the
patient entered from. While the pose moves less than `track_radius_deg` between calls and stays on the same
adjacent maps, each map's safe point follows the local minimum of the distance to the boundary of S that it
followed on the previous call (Newton from the previous boundary parameter on a single zone; the refined
boundary samples around the previous safe point where zones overlap or meet the range of motion), instead of
the global nearest point. The high stiffness inside a zone then pushes the patient back the way they came.
The side is given up, and the nearest point taken, when the followed point is more than SWITCH_RATIO (2)
times farther than the nearest one, or when the followed minimum vanishes (it would move more than
_TRACK_STEP_DEG in one call): the switch happens in a band past the medial axis (in a strip of zone, 2/3 of
the way across), once, with no chattering when the patient wavers around the axis. The reference still
jumps at that switch, by the width of the zone there; the control process limits the rate of its command on
top of this. `reference(alpha)` is therefore stateful: `reset()` forgets the memory (call it when a session
starts or the zones change), and `hysteresis=False` gives the memoryless nearest point.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controller.errors import KinematicsError, ZoneError
from controller.safety.map_safe_set import MapSafeSet
from controller.safety.range_of_motion import RangeOfMotion
from controller.zones import Ellipse, ZoneSet, closest_point_local, local_closest_beta

__all__ = ["MapReference", "SafetyField", "SafetyReference"]


@dataclass(frozen=True, slots=True)
class MapReference:
    """One adjacent map: its index and AR (deg), its interpolation weight, its safe point [PE, SE] (deg),
    and whether the pose was inside one of its zones."""

    index: int
    ar: float
    weight: float
    point: np.ndarray
    unsafe: bool


class SafetyReference(NamedTuple):
    """alpha: (3,) reference [AR, PE, SE] in degrees; unsafe: in a zone on an adjacent map or outside the
    range of motion; outside_rom: the pose is outside the range of motion; maps: the two adjacent maps."""

    alpha: np.ndarray
    unsafe: bool
    outside_rom: bool
    maps: tuple[MapReference, MapReference]


class _Memory(NamedTuple):
    """Per map: the last pose (pe, se), its safe point (q_pe, q_se), and the ellipse and boundary parameter
    it was projected onto (ellipse -1: the safe set's boundary in general)."""

    ellipse: int
    beta: float
    pe: float
    se: float
    q_pe: float
    q_se: float


# A continued safe point may move at most this much more than the pose did (deg, and a gain on the pose's
# step); beyond it the local minimum it followed has vanished and the global nearest point is taken.
_TRACK_STEP_DEG = 1.0
_TRACK_GAIN = 10.0
# The side kept is given up once its point is this many times farther than the nearest safe point: a band
# around the medial axis (in a strip of zone, at 2/3 of the way across) instead of the axis itself.
SWITCH_RATIO = 2.0


def _keeps_side(pe: float, se: float, tracked: tuple[float, float], nearest: tuple[float, float]) -> bool:
    """Whether the continued safe point is still within SWITCH_RATIO of the nearest one's distance."""
    d_tracked = math.hypot(tracked[0] - pe, tracked[1] - se)
    return d_tracked <= SWITCH_RATIO * math.hypot(nearest[0] - pe, nearest[1] - se) + 1e-12


class SafetyField:
    """Safe references from a ZoneSet within a range of motion. See the module docstring for the contract."""

    def __init__(
        self,
        zones: ZoneSet,
        rom: RangeOfMotion | None = None,
        hysteresis: bool = True,
        track_radius_deg: float = 4.0,
    ) -> None:
        if not isinstance(zones, ZoneSet):
            raise ZoneError(f"SafetyField needs a ZoneSet, got {type(zones).__name__}")
        self.zones = zones
        self.rom = (rom or RangeOfMotion()).checked()
        self.hysteresis = hysteresis
        self.track_radius_deg = float(track_radius_deg)
        self._ar = [float(x) for x in zones.ar]
        box = (*self.rom.pe, *self.rom.se)
        self._maps = [MapSafeSet(list(z), box) for z in zones]
        self._memory: dict[int, _Memory] = {}
        empty = [self._ar[i] for i in self._reachable_maps() if self._maps[i].empty]
        if empty:
            raise ZoneError(
                f"no safe pose is left inside the range of motion on the maps at AR = {empty} deg: "
                "raise the threshold or narrow the AR range of motion"
            )

    def _reachable_maps(self) -> list[int]:
        lo, hi = self.rom.ar
        i_lo = self._adjacent(lo)[0]
        i_hi = self._adjacent(hi)[1]
        return list(range(i_lo, i_hi + 1))

    def _adjacent(self, ar: float) -> tuple[int, int, float]:
        """Indices of the two maps around ar and the weight of the second one."""
        n = len(self._ar)
        j = bisect.bisect_right(self._ar, ar) - 1
        if j < 0:
            return 0, 1, 0.0
        if j >= n - 1:
            return n - 2, n - 1, 1.0
        return j, j + 1, (ar - self._ar[j]) / (self._ar[j + 1] - self._ar[j])

    def reset(self) -> None:
        """Forget which side of each zone the patient entered from."""
        self._memory.clear()

    def reference(self, alpha: np.ndarray | list[float] | tuple[float, float, float]) -> SafetyReference:
        """The safe reference for alpha = [AR, PE, SE] (degrees). Raises KinematicsError on bad input."""
        try:
            ar, pe, se = (float(v) for v in alpha)
        except (TypeError, ValueError) as exc:
            raise KinematicsError(f"alpha must be 3 numbers [AR, PE, SE] in degrees, got {alpha!r}") from exc
        if not (math.isfinite(ar) and math.isfinite(pe) and math.isfinite(se)):
            raise KinematicsError(f"alpha must be finite, got [{ar}, {pe}, {se}]")
        rom = self.rom
        ar_ref = min(max(ar, rom.ar[0]), rom.ar[1])
        outside = ar_ref != ar or not (rom.pe[0] <= pe <= rom.pe[1] and rom.se[0] <= se <= rom.se[1])
        i0, i1, w = self._adjacent(ar_ref)
        if len(self._memory) > 2 or any(i not in (i0, i1) for i in self._memory):
            # memory is of the previous tick only: a map left behind forgets its side
            self._memory = {i: m for i, m in self._memory.items() if i in (i0, i1)}
        r0 = self._map_reference(i0, 1.0 - w, pe, se)
        r1 = self._map_reference(i1, w, pe, se)
        # interpolate the offsets from the pose, so that a pose safe on both maps is returned bit for bit
        p_pe = pe + (1.0 - w) * (r0.point[0] - pe) + w * (r1.point[0] - pe)
        p_se = se + (1.0 - w) * (r0.point[1] - se) + w * (r1.point[1] - se)
        # both safe points are in the box, so is their blend; the clamp only removes rounding
        p_pe = min(max(p_pe, rom.pe[0]), rom.pe[1])
        p_se = min(max(p_se, rom.se[0]), rom.se[1])
        unsafe = outside or (r0.unsafe and r0.weight > 0.0) or (r1.unsafe and r1.weight > 0.0)
        return SafetyReference(np.array([ar_ref, p_pe, p_se]), unsafe, outside, (r0, r1))

    def _map_reference(self, i: int, weight: float, pe: float, se: float) -> MapReference:
        safe_set = self._maps[i]
        inside = safe_set.containing(pe, se)
        if not inside and safe_set.in_box(pe, se):
            self._memory.pop(i, None)
            return MapReference(i, self._ar[i], weight, np.array([pe, se]), False)
        memory = self._memory.get(i) if self.hysteresis else None
        if memory is not None and math.hypot(pe - memory.pe, se - memory.se) > self.track_radius_deg:
            memory = None  # a jump of the pose itself (a new session, a test): nothing to continue from
        point: tuple[float, float] | None = None
        k, beta = -1, math.nan
        if len(inside) == 1:
            k = inside[0]
            point, beta = self._footpoint(safe_set, k, pe, se, memory)
        elif not inside:
            point = safe_set.clipped_if_safe(pe, se)  # projection onto the box: continuous, no memory needed
        if point is None:
            k = -1
            if memory is not None:
                tracked = safe_set.nearest_safe_near(pe, se, (memory.q_pe, memory.q_se))
                moved = math.hypot(tracked[0] - memory.q_pe, tracked[1] - memory.q_se)
                if moved <= max(_TRACK_STEP_DEG, _TRACK_GAIN * math.hypot(pe - memory.pe, se - memory.se)):
                    # the nearest safe point is at least the depth below every zone the pose is in: when the
                    # followed point passes the side test against that bound, the nearest need not be found
                    d_tracked = math.hypot(tracked[0] - pe, tracked[1] - se)
                    if d_tracked <= SWITCH_RATIO * safe_set.distance_lower_bound(pe, se, inside):
                        point = tracked
                    else:
                        nearest = safe_set.nearest_safe(pe, se)
                        point = tracked if _keeps_side(pe, se, tracked, nearest) else nearest
            if point is None:
                point = safe_set.nearest_safe(pe, se)
        if self.hysteresis:
            self._memory[i] = _Memory(k, beta, pe, se, point[0], point[1])
        return MapReference(i, self._ar[i], weight, np.array(point), bool(inside))

    @staticmethod
    def _footpoint(
        safe_set: MapSafeSet, k: int, pe: float, se: float, memory: _Memory | None
    ) -> tuple[tuple[float, float] | None, float]:
        """The nearest point on ellipse k, continued from memory while that keeps the side, else global,
        with its parameter; the point is None when another zone or the range of motion hides it."""
        z = safe_set.ellipses[k]
        x, y = z.to_local_xy(pe, se)
        fx, fy = closest_point_local(z.a, z.b, x, y)
        beta = math.atan2(fy / z.b, fx / z.a)
        if memory is not None:
            if memory.ellipse == k:
                beta0 = memory.beta
            else:  # continue from the previous safe point, wherever it was: its angle seen from this zone
                qx, qy = z.to_local_xy(memory.q_pe, memory.q_se)
                beta0 = math.atan2(qy / z.b, qx / z.a)
            tracked = local_closest_beta(z.a, z.b, x, y, beta0)
            if tracked is not None and _keeps_side(pe, se, z.boundary_point(tracked), z.boundary_point(beta)):
                beta = tracked
        q = z.boundary_point(beta)
        return (q if safe_set.is_safe(*q, skip=k) else None), beta

    def ellipses(self, i: int) -> tuple[Ellipse, ...]:
        """The zones of map i (as in the ZoneSet)."""
        return self.zones[i]
