"""Strain-map sets stored for a patient (cuffguard .npz files) and their zone previews."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, Field

from app.models.patient import RangeOfMotion
from app.models.threshold import ThresholdStored
from controller.zones import ZoneMethod


class AxisPublic(BaseModel):
    first_deg: float
    last_deg: float
    step_deg: float
    count: int


class GridPublic(BaseModel):
    ar: AxisPublic
    pe: AxisPublic
    se: AxisPublic


class MapLevelPublic(BaseModel):
    """One activation level of the file: the conditions it was computed for."""

    model: str
    activation: float = Field(description="muscle activation, 0..1")
    speed: float = Field(description="deg/s")
    load: float = Field(description="N")
    source: str
    created: str = Field(description="ISO 8601 UTC")
    invalid_poses: int = Field(description="number of poses that could not be computed")


class StrainMapPublic(BaseModel):
    id: int
    patient_id: int
    label: str = Field(description="the uploaded file's name, for display (the server names the stored file)")
    size_bytes: int
    sha256: str
    tendons: list[str]
    grid: GridPublic
    levels: list[MapLevelPublic]
    created_at: datetime = Field(description="UTC")
    created_by: str


class MapZones(BaseModel):
    index: int = Field(description="map index into the AR axis")
    ar_deg: float
    zones: list[dict[str, Any]] = Field(description='ellipses {"center": [PE, SE] deg, "A": 2x2}: d^T A d < 1 inside')


class ZonePreview(BaseModel):
    patient_id: int
    map_id: int
    threshold: ThresholdStored
    method: ZoneMethod
    range_of_motion: RangeOfMotion
    safe_pose_left: bool = Field(description="false if some reachable map has no safe pose in the range of motion")
    warning: str | None = None
    safe_share_percent: float = Field(
        description="percent of the grid poses within the range of motion, on the maps it reaches, in no zone"
    )
    little_safe_warning: str | None = Field(
        description="set when safe_share_percent is below app.store.zone_preview.SAFE_SHARE_WARN_PERCENT (25 %):"
        " most of the range of motion is unsafe, the robot would guide the arm over long distances"
    )
    zone_count: int
    maps: list[MapZones] = Field(description="the maps reachable within the range of motion's AR (and neighbours)")
