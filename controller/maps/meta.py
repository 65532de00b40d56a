"""StrainMapMeta: the conditions a strain-map set was computed for (public from controller.maps)."""

from __future__ import annotations

import json
from datetime import UTC, datetime, timedelta
from typing import Any

import pydantic

from controller.errors import StrainMapError


def _utc_now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


class StrainMapMeta(pydantic.BaseModel):
    """The conditions a strain-map set was computed for.

    model: the musculoskeletal model (or generator) name.
    activation: rotator-cuff muscle activation, 0..1 (0 = passive), dimensionless.
    speed: arm speed in deg/s, >= 0 (default 0: quasi-static).
    load: external load at the hand/brace in N, >= 0 (default 0).
    source: where the maps come from ("synthetic", "baton", "opensim", ...).
    created: ISO 8601 time in UTC of the computation (default: now, "YYYY-MM-DDTHH:MM:SSZ").
    invalid_poses: [AR, PE, SE] in degrees of the poses that could not be computed (default none).
    details: provenance of a generated set (model file, coordinates, tendon groups, OpenSim version, ...).
    Floats must be finite. Invalid values raise StrainMapError from StrainMapMeta(...) and from_json();
    pydantic's model_validate*() wrap it in a ValidationError (both are ValueErrors).
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    model: str = pydantic.Field(min_length=1)
    activation: float = pydantic.Field(ge=0.0, le=1.0)
    speed: float = pydantic.Field(default=0.0, ge=0.0)
    load: float = pydantic.Field(default=0.0, ge=0.0)
    source: str = pydantic.Field(min_length=1)
    created: str = pydantic.Field(default_factory=_utc_now)
    invalid_poses: tuple[tuple[float, float, float], ...] = ()
    details: dict[str, Any] = pydantic.Field(default_factory=dict)

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except pydantic.ValidationError as e:
            raise StrainMapError(f"invalid strain-map metadata: {_describe(e)}") from e

    @pydantic.field_validator("created")
    @classmethod
    def _check_created(cls, value: str) -> str:
        try:
            t = datetime.fromisoformat(value)
        except ValueError as e:
            raise ValueError("must be an ISO 8601 time, e.g. 2024-05-01T12:00:00Z") from e
        if t.utcoffset() != timedelta(0):
            raise ValueError("must be in UTC (suffix Z or +00:00)")
        return value

    @classmethod
    def from_json(cls, text: str | bytes) -> StrainMapMeta:
        """Parse metadata from a JSON object; StrainMapError if invalid."""
        try:
            data = json.loads(text)
        except ValueError as e:
            raise StrainMapError(f"strain-map metadata is not valid JSON: {e}") from e
        if not isinstance(data, dict):
            raise StrainMapError(f"strain-map metadata must be a JSON object, got {type(data).__name__}")
        return cls(**data)  # pydantic calls this __init__ for every validation path, so errors are ours


def _describe(e: pydantic.ValidationError) -> str:
    parts = [
        f"{'.'.join(map(str, err['loc'])) or 'meta'}: {err['msg']} (got {err.get('input')!r})" for err in e.errors()
    ]
    return "; ".join(parts)
