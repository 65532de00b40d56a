"""Zone previews of a stored strain-map set for a threshold, within the patient's range of motion.

Maps and zones are cached in memory (a few sets; zones per threshold and method), since computing the zones
of a full set takes ~0.3 s. The reachable maps are those a session could use: the maps whose AR lies within
the range of motion's AR and the neighbours bracketing its ends (the safety field interpolates between two).
controller.safety.SafetyField checks that every reachable map keeps a safe pose inside the range of motion.
"""

from __future__ import annotations

import bisect
import tempfile
import threading
from functools import lru_cache
from pathlib import Path

import numpy as np

from app.core.errors import InvalidInput
from app.models.patient import RangeOfMotion
from app.models.strainmaps import MapZones, ZonePreview
from app.models.threshold import ThresholdStored
from app.store.maps import stored_path
from app.store.tables import StrainMapFile
from controller import safety
from controller.errors import StrainMapError, ZoneError
from controller.maps import StrainMapSet
from controller.zones import ZoneSet, compute_zones

_PLOT_LOCK = threading.Lock()  # matplotlib's pyplot is not thread-safe; requests run in a thread pool


@lru_cache(maxsize=8)
def _load(path: Path, activation: float | None) -> StrainMapSet:
    return StrainMapSet.load(path, activation)


@lru_cache(maxsize=64)
def _zones(path: Path, activation: float | None, threshold_json: str, method: str) -> ZoneSet:
    maps = _load(path, activation)
    threshold = ThresholdStored.model_validate_json(threshold_json)
    return compute_zones(maps, threshold.for_zones(maps.tendons), method)


def load_maps_and_zones(
    maps_dir: Path, row: StrainMapFile, threshold: ThresholdStored, method: str, activation: float | None
) -> tuple[StrainMapSet, ZoneSet]:
    path = stored_path(maps_dir, row)
    try:
        maps = _load(path, activation)
        return maps, _zones(path, activation, threshold.model_dump_json(), method)
    except StrainMapError as exc:
        raise InvalidInput(str(exc).replace(str(path), f"strain maps {row.id}"), field="query.activation") from exc
    except ZoneError as exc:
        raise InvalidInput(str(exc), field="query.threshold") from exc


def reachable_maps(ar: list[float], rom: RangeOfMotion) -> list[int]:
    lo = max(bisect.bisect_right(ar, rom.ar_deg.low) - 1, 0)
    hi = min(bisect.bisect_left(ar, rom.ar_deg.high), len(ar) - 1)
    return list(range(lo, hi + 1))


# Below this share of the range of motion's grid poses outside every zone the preview warns. On the demo maps
# over the thesis's range of motion the share is 0 % at a 0.5 % threshold, 1 % at 0.75 %, 12.5 % at 1.0 %, 39 %
# at 1.5 % and 75 % at the thesis's 2.4 %; sessions at 0.5-1.0 % guided the arm 60-100 deg (median 63-87 deg
# from a random unsafe pose to its safe reference) and ended in the joint-speed safe state within 0.26 s (the
# reviewer's measurement), while the preview said nothing. A quarter separates those from thresholds that leave
# the patient room to move; it is a prompt to check the threshold, not a clinical limit.
SAFE_SHARE_WARN_PERCENT = 25.0


def safe_share_percent(zones: ZoneSet, rom: RangeOfMotion, maps: list[int]) -> float:
    """The percent of grid poses [PE, SE] within the range of motion's PE and SE ranges, over `maps` (indices),
    that lie in no zone of their map: 100 with no zones, 0 when every one is in a zone."""
    pe, se = np.meshgrid(zones.pe, zones.se, indexing="ij")
    in_rom = (pe >= rom.pe_deg.low) & (pe <= rom.pe_deg.high) & (se >= rom.se_deg.low) & (se <= rom.se_deg.high)
    points = np.stack([pe[in_rom], se[in_rom]], axis=-1)  # (n, 2) degrees
    if not len(points) or not maps:
        return 0.0
    safe = 0
    for i in maps:
        outside = np.ones(len(points), dtype=bool)
        for e in zones[i]:
            d = points - e.center
            outside &= np.einsum("ni,ij,nj->n", d, e.A, d) >= 1.0  # not strictly inside (Ellipse.contains)
        safe += int(np.count_nonzero(outside))
    return 100.0 * safe / (len(points) * len(maps))


def _little_safe_warning(share: float) -> str:
    return (
        f"only {share:.0f} % of the range of motion is safe at this threshold (below {SAFE_SHARE_WARN_PERCENT:g} %):"
        " most of it is unsafe, and the robot would guide the arm over long distances; check the threshold"
    )


def preview(
    maps_dir: Path, row: StrainMapFile, threshold: ThresholdStored, method: str, rom: RangeOfMotion,
    activation: float | None,
) -> ZonePreview:  # fmt: skip
    _maps, zones = load_maps_and_zones(maps_dir, row, threshold, method, activation)
    warning = None
    try:
        safety.SafetyField(zones, rom.for_controller())
    except ZoneError as exc:
        warning = str(exc)
    ar = [float(a) for a in zones.ar]
    reachable = reachable_maps(ar, rom)
    share = safe_share_percent(zones, rom, reachable)
    little_safe = _little_safe_warning(share) if share < SAFE_SHARE_WARN_PERCENT else None
    per_map = [MapZones(index=i, ar_deg=ar[i], zones=[e.to_dict() for e in zones[i]]) for i in reachable]
    return ZonePreview(
        patient_id=row.patient_id, map_id=row.id, threshold=threshold, method=method,  # type: ignore[arg-type]
        range_of_motion=rom, safe_pose_left=warning is None, warning=warning, safe_share_percent=share,
        little_safe_warning=little_safe, zone_count=sum(len(m.zones) for m in per_map), maps=per_map,
    )  # fmt: skip


def preview_png(
    maps_dir: Path, tmp_dir: Path, row: StrainMapFile, threshold: ThresholdStored, method: str, ar_deg: float,
    activation: float | None,
) -> bytes:  # fmt: skip
    from app.figures import plot_zones  # matplotlib: loaded on the first figure, not at start

    maps, zones = load_maps_and_zones(maps_dir, row, threshold, method, activation)
    index = maps.map_index(ar_deg)
    with _PLOT_LOCK, tempfile.TemporaryDirectory(dir=tmp_dir) as folder:
        path = plot_zones(maps, zones, [index], Path(folder) / "zones.png")
        return path.read_bytes()
