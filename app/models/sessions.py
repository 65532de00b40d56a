"""Sessions: the request (patient, maps, threshold, mode, stiffness, backend, scenario, timing) and the state."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal, Self

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationInfo, model_validator

from app.models.common import Finite
from app.models.ids import StrictId
from app.models.patient import RangeOfMotion as PatientRangeOfMotion
from app.models.plan_phase import PlanApplied, Week
from app.models.threshold import ThresholdBase, ThresholdStored
from controller.backends import ScenarioName
from controller.control.backend_options import BackendKind
from controller.control.config import (
    STIFFNESS_POS_N_M,
    STIFFNESS_ROT_NM_RAD,
    SessionConfig,
    StiffnessPos,
    StiffnessRot,
)
from controller.control.modes import ModeName
from controller.safety import RangeOfMotion

THESIS_ROM = RangeOfMotion()  # the held angles of a mode lie in the thesis's ranges (degrees)

SessionStatus = Literal["created", "running", "paused", "stopping", "finished", "failed", "safe_state"]
ACTIVE: tuple[str, ...] = ("running", "paused", "stopping")
ENDED: tuple[str, ...] = ("finished", "failed", "safe_state")

# a held angle of an exercise mode, within the thesis's ranges (degrees); a session's and a plan's
HeldAr = Annotated[Finite, Field(ge=THESIS_ROM.ar[0], le=THESIS_ROM.ar[1])]
HeldPe = Annotated[Finite, Field(ge=THESIS_ROM.pe[0], le=THESIS_ROM.pe[1])]
HeldSe = Annotated[Finite, Field(ge=THESIS_ROM.se[0], le=THESIS_ROM.se[1])]
SessionDuration = Annotated[float, Field(gt=0, le=4 * 3600, allow_inf_nan=False)]  # seconds, up to 4 h


# The stiffness a session or a plan may ask for, inclusive: a plausibility bound against typing mistakes (0.001
# instead of 400 guides the arm with 0.01 Nm), not a clinical recommendation. The floors are a quarter of the
# thesis's safe positional stiffness (400 N/m) and a third of its safe rotational one (15 Nm/rad; a sixth of the
# unsafe 30): well below what the thesis used, yet enough to guide the arm back to a safe pose. The highs are the
# controller's (controller.control.config). Stored sessions and plans keep the controller's wider (0, high] range,
# so that a record from before these floors still loads.
PLAUSIBLE_STIFFNESS_POS_N_M = (100.0, STIFFNESS_POS_N_M[1])
PLAUSIBLE_STIFFNESS_ROT_NM_RAD = (5.0, STIFFNESS_ROT_NM_RAD[1])


def _within(value: float, info: ValidationInfo, bounds: tuple[float, float], unit: str) -> float:
    low, high = bounds
    if not low <= value <= high:
        raise ValueError(
            f"{info.field_name} {value:g} {unit} is outside the plausible range {low:g}..{high:g} {unit} (a session's"
            f" or plan's stiffness; the thesis used {SessionConfig.model_fields[str(info.field_name)].default:g})"
        )
    return value


def _pos_within(value: float, info: ValidationInfo) -> float:
    return _within(value, info, PLAUSIBLE_STIFFNESS_POS_N_M, "N/m")


def _rot_within(value: float, info: ValidationInfo) -> float:
    return _within(value, info, PLAUSIBLE_STIFFNESS_ROT_NM_RAD, "Nm/rad")


_POS_SCHEMA = {"minimum": PLAUSIBLE_STIFFNESS_POS_N_M[0], "maximum": PLAUSIBLE_STIFFNESS_POS_N_M[1]}
_ROT_SCHEMA = {"minimum": PLAUSIBLE_STIFFNESS_ROT_NM_RAD[0], "maximum": PLAUSIBLE_STIFFNESS_ROT_NM_RAD[1]}
PlausibleStiffnessPos = Annotated[
    float, Field(allow_inf_nan=False, json_schema_extra=_POS_SCHEMA), AfterValidator(_pos_within)
]
PlausibleStiffnessRot = Annotated[
    float, Field(allow_inf_nan=False, json_schema_extra=_ROT_SCHEMA), AfterValidator(_rot_within)
]


class StiffnessStored(BaseModel):
    """Cartesian stiffness of the impedance law as stored and shown (the controller's range, older records too);
    unset values keep the thesis's (800 N/m, 30 Nm/rad unsafe; 400 N/m, 15 Nm/rad safe). What the API takes is
    Stiffness."""

    model_config = ConfigDict(extra="forbid")

    k_high_pos: StiffnessPos | None = Field(default=None, description="N/m, when unsafe")
    k_high_rot: StiffnessRot | None = Field(default=None, description="Nm/rad, when unsafe")
    k_low_pos: StiffnessPos | None = Field(default=None, description="N/m, when safe")
    k_low_rot: StiffnessRot | None = Field(default=None, description="Nm/rad, when safe")

    @model_validator(mode="after")
    def _low_not_above_high(self) -> Self:
        """k_low <= k_high for position and rotation, an unset one taken at its default: the law stiffens when
        unsafe, never softens."""
        for kind, unit in (("pos", "N/m"), ("rot", "Nm/rad")):
            low, high = (getattr(self, f"k_{level}_{kind}") for level in ("low", "high"))
            lo = low if low is not None else SessionConfig.model_fields[f"k_low_{kind}"].default
            hi = high if high is not None else SessionConfig.model_fields[f"k_high_{kind}"].default
            if lo > hi:
                raise ValueError(
                    f"k_low_{kind} ({lo:g} {unit}, when safe) must not exceed k_high_{kind} ({hi:g} {unit}, when"
                    " unsafe): the robot stiffens in an unsafe zone, it never softens"
                )
        return self


_POS_RANGE = "{:g}..{:g}".format(*PLAUSIBLE_STIFFNESS_POS_N_M)
_ROT_RANGE = "{:g}..{:g}".format(*PLAUSIBLE_STIFFNESS_ROT_NM_RAD)


class Stiffness(StiffnessStored):
    """The stiffness a session or a plan takes: each value in its plausible range (PLAUSIBLE_STIFFNESS_*)."""

    k_high_pos: PlausibleStiffnessPos | None = Field(default=None, description=f"N/m, when unsafe, {_POS_RANGE}")
    k_high_rot: PlausibleStiffnessRot | None = Field(default=None, description=f"Nm/rad, when unsafe, {_ROT_RANGE}")
    k_low_pos: PlausibleStiffnessPos | None = Field(default=None, description=f"N/m, when safe, {_POS_RANGE}")
    k_low_rot: PlausibleStiffnessRot | None = Field(default=None, description=f"Nm/rad, when safe, {_ROT_RANGE}")


class SessionBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    patient_id: StrictId = Field(description="the patient")
    map_id: StrictId | None = Field(default=None, description="strain-map set; default: the newest")
    threshold: ThresholdBase | None = Field(default=None, description="default: the patient's current threshold")
    mode: ModeName = Field(default="free", description="exercise mode")
    mode_ar_deg: HeldAr | None = Field(default=None, description="held AR (fixed_ar), degrees")
    mode_pe_deg: HeldPe | None = Field(default=None, description="held PE (fixed_position), deg")
    mode_se_deg: HeldSe | None = Field(default=None, description="held SE (fixed_position), deg")
    stiffness: Stiffness = Field(default_factory=Stiffness)
    backend: BackendKind = Field(
        default="mujoco", description="mujoco: the stand-in; fri: the server's robot over FRI (GET /api/options)"
    )
    scenario: ScenarioName = Field(default="exp3", description="the simulated patient's behaviour (MuJoCo stand-in)")
    seed: int = Field(default=0, ge=0, le=2**31, strict=True, description="drives the 'explore' scenario")
    duration_s: SessionDuration = Field(default=30.0, description="seconds")
    rate_hz: float = Field(default=500.0, ge=200, le=1000, description="control rate, Hz")
    realtime: bool = Field(default=True, description="false: simulate as fast as possible")
    plan_id: StrictId | None = Field(
        default=None, description="a therapy plan (GET /api/plans): its fields unless given here"
    )
    week_after_surgery: Week | None = Field(
        default=None, description="the week that picks a plan's phase; default: from the profile's surgery date"
    )

    @model_validator(mode="after")
    def _mode_angles(self) -> Self:
        if self.mode == "fixed_ar" and self.mode_ar_deg is None:
            raise ValueError("mode_ar_deg is required for mode fixed_ar")
        if self.mode == "fixed_position" and (self.mode_pe_deg is None or self.mode_se_deg is None):
            raise ValueError("mode_pe_deg and mode_se_deg are required for mode fixed_position")
        return self


class SessionCreate(SessionBase):
    """POST /api/sessions."""


class SessionPublic(SessionBase):
    id: int
    map_id: int | None = Field(description="the strain-map set used (null: deleted since)")
    threshold: ThresholdStored | None  # type: ignore[assignment]  # as stored (older records too)
    stiffness: StiffnessStored = Field(default_factory=StiffnessStored)  # type: ignore[assignment]  # as stored
    robot: str = Field(description="the robot it runs on (one active session per robot)")
    status: SessionStatus
    reason: str = Field(description="why it ended (or failed), or what is wrong while it runs")
    unresponsive: bool = Field(description="running, but no telemetry for several seconds")
    exit_code: int | None = Field(description="the control process's exit status (null: unknown or running)")
    created_by: str
    created_at: datetime = Field(description="UTC")
    started_at: datetime | None = Field(description="UTC")
    finished_at: datetime | None = Field(description="UTC")
    summary: dict[str, Any] | None = Field(default=None, description="the log's summary (lists: ended sessions)")
    plan: PlanApplied | None = Field(default=None, description="what it took from its plan (null: no plan)")
    range_of_motion: PatientRangeOfMotion | None = Field(
        default=None, description="its range of motion: the patient's, narrowed by the plan's (null: older records)"
    )
    foxglove_live: bool = Field(
        description="served live to Foxglove now, at the WebSocket /api/sessions/{id}/foxglove: started by a server"
        " with --foxglove-live and active (running, paused or stopping); false otherwise"
    )
