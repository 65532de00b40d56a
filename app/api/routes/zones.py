"""Zone preview: the unsafe zones a threshold gives on a patient's strain maps, as JSON or as a PNG of one map."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response
from fastapi.concurrency import run_in_threadpool
from sqlalchemy.orm import Session

from app.api.deps import MAX_ID, ContextDep, DbDep, PatientId, PatientReader
from app.core.errors import InvalidInput
from app.models.ids import ID_TEXT
from app.models.patient import RangeOfMotion
from app.models.strainmaps import ZonePreview
from app.models.threshold import ThresholdStored
from app.store import maps, patients, zone_preview
from app.store.tables import StrainMapFile
from controller.strain_limits import THRESHOLD_PERCENT
from controller.zones import ZoneMethod

router = APIRouter(prefix="/api/patients/{patient_id}", tags=["zones"])

ThresholdQuery = Annotated[
    float | None,
    Query(
        ge=THRESHOLD_PERCENT[0],
        le=THRESHOLD_PERCENT[1],
        allow_inf_nan=False,
        description=f"overall threshold in percent, {THRESHOLD_PERCENT[0]:g}..{THRESHOLD_PERCENT[1]:g} (the clinical"
        " range; default: the patient's)",
    ),
]
MethodQuery = Annotated[ZoneMethod, Query(description="mvee (the thesis) or tight (split loose zones)")]
MapQuery = Annotated[int | None, ID_TEXT, Query(ge=1, le=MAX_ID, description="strain-map set id (default: the newest)")]
ActivationQuery = Annotated[
    float | None, Query(ge=0.0, le=1.0, allow_inf_nan=False, description="activation level, for multi-level files")
]


def _inputs(
    db: Session, patient_id: int, threshold: float | None, map_id: int | None
) -> tuple[StrainMapFile, ThresholdStored, RangeOfMotion]:
    patient = patients.get_patient(db, patient_id)
    row = maps.latest_maps(db, patient_id) if map_id is None else maps.get_maps(db, patient_id, map_id)
    if threshold is not None:
        value = ThresholdStored(overall_percent=threshold)
    elif patient.threshold is not None:
        value = ThresholdStored.model_validate(patient.threshold)
    else:
        raise InvalidInput(
            "threshold: this patient has no threshold yet: set one under Threshold (or give one for this preview)",
            field="query.threshold",
        )
    return row, value, RangeOfMotion.model_validate(patient.range_of_motion)


@router.get("/zones", response_model=ZonePreview)
async def zones(
    patient_id: PatientId,
    _: PatientReader,
    context: ContextDep,
    db: DbDep,
    threshold: ThresholdQuery = None,
    method: MethodQuery = "mvee",
    map_id: MapQuery = None,
    activation: ActivationQuery = None,
) -> ZonePreview:
    """The zones per map reachable within the patient's range of motion. `threshold` (overall, percent) replaces
    the patient's threshold for this preview; without it the patient's current one (with per-tendon values) is used."""
    row, value, rom = _inputs(db, patient_id, threshold, map_id)
    return await run_in_threadpool(zone_preview.preview, context.settings.maps_dir, row, value, method, rom, activation)


@router.get("/zones.png", response_class=Response, responses={200: {"content": {"image/png": {}}}})
async def zones_png(
    patient_id: PatientId,
    _: PatientReader,
    context: ContextDep,
    db: DbDep,
    ar: Annotated[float, Query(ge=-90.0, le=90.0, allow_inf_nan=False, description="AR of the map, degrees")] = 0.0,
    threshold: ThresholdQuery = None,
    method: MethodQuery = "mvee",
    map_id: MapQuery = None,
    activation: ActivationQuery = None,
) -> Response:
    """A PNG of the map nearest to `ar` (degrees) with its strain, unsafe grid points and zones."""
    row, value, _rom = _inputs(db, patient_id, threshold, map_id)
    s = context.settings
    png = await run_in_threadpool(zone_preview.preview_png, s.maps_dir, s.tmp_dir, row, value, method, ar, activation)
    return Response(png, media_type="image/png")
