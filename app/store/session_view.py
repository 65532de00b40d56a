"""What the patient view draws for a session: the strain maps it runs on (max over tendons), and the zones
that its current threshold gives (recomputed here with the control process's own function and inputs:
controller.zones.compute_zones on the same file, threshold and method, so both see the same ellipses).

The maps and zones are cached (app.store.zone_preview's caches: a few files, zones per threshold and method).
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from app.core.errors import Conflict
from app.models.session_view import SessionView
from app.models.threshold import ThresholdStored
from app.store.tables import SessionRecord
from app.store.zone_preview import _load
from controller.control.config import SessionConfig
from controller.errors import StrainMapError, ZoneError
from controller.zones import ZoneSet, compute_zones

STRAIN_DECIMALS = 2  # 0.01 % strain: far below any threshold step, and half the bytes of full precision


@lru_cache(maxsize=32)
def _zones(path: Path, threshold_json: str, method: str) -> ZoneSet:
    return compute_zones(_load(path, None), json.loads(threshold_json), method)


@lru_cache(maxsize=8)
def _strain_max(path: Path) -> tuple[list[list[list[float]]], float]:
    combined = _load(path, None).combined()
    return np.round(combined, STRAIN_DECIMALS).tolist(), float(combined.max())


def session_view(row: SessionRecord) -> SessionView:
    """The view of `row` (any status). Conflict if its strain maps are gone or cannot be read."""
    config = SessionConfig.model_validate(row.config)
    threshold = ThresholdStored.model_validate(row.request["threshold"])
    path = Path(config.maps_path)
    try:
        maps = _load(path, None)
        zone_threshold = threshold.for_zones(maps.tendons)
        zones = _zones(path, json.dumps(zone_threshold, sort_keys=True), config.zone_method)
        strain, strain_top = _strain_max(path)
    except (FileNotFoundError, StrainMapError, ZoneError) as exc:
        raise Conflict(f"session {row.id}'s strain maps cannot be shown: {exc}") from exc
    rom = config.rom()
    return SessionView(
        session_id=row.id, patient_id=row.patient_id, status=row.status, tendons=list(maps.tendons),
        ar_deg=maps.ar.tolist(), pe_deg=maps.pe.tolist(), se_deg=maps.se.tolist(),
        threshold=threshold, zone_method=config.zone_method,
        range_of_motion={"ar_deg": list(rom.ar), "pe_deg": list(rom.pe), "se_deg": list(rom.se)},
        strain_max=strain, strain_top=strain_top,
        zones=[[e.to_dict() for e in zones[i]] for i in range(len(maps.ar))],
    )  # fmt: skip
