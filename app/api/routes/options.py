"""The option lists and bounds the browser builds its forms from (GET /api/options), so that no name or bound is
typed again in web/: each comes from its one definition in controller/ or app/models/."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, Field

from app.api.deps import ContextDep, CurrentUser
from app.core.robots import FriRobot
from app.models.patient import SIDES, THESIS_ROM, Side
from app.models.sessions import (
    PLAUSIBLE_STIFFNESS_POS_N_M,
    PLAUSIBLE_STIFFNESS_ROT_NM_RAD,
    SessionBase,
    Stiffness,
)
from controller.backends import SCENARIOS, ScenarioName
from controller.body_size import BODY_MASS_KG, UPPER_ARM_LENGTH_M
from controller.control.backend_options import BackendKind
from controller.control.config import SessionConfig
from controller.control.modes import MODES, ModeName
from controller.maps import TENDONS, Tendon
from controller.strain_limits import THRESHOLD_PERCENT
from controller.zones import ZONE_METHODS, ZoneMethod

router = APIRouter(prefix="/api/options", tags=["options"])


class Bounds(BaseModel):
    low: float
    high: float


class StiffnessOption(Bounds):
    default: float = Field(description="the value when the request leaves it unset")


class Options(BaseModel):
    zone_methods: list[ZoneMethod]
    modes: list[ModeName] = Field(description="exercise modes")
    scenarios: list[ScenarioName] = Field(description="the simulated patient's behaviours (MuJoCo stand-in)")
    tendons: list[Tendon]
    affected_sides: list[Side]
    range_of_motion_deg: dict[str, Bounds] = Field(description="the thesis's ranges, ar, pe, se: the widest allowed")
    upper_arm_length_m: Bounds
    body_mass_kg: Bounds
    threshold_percent: Bounds = Field(description="a threshold's clinical range in percent strain, inclusive")
    stiffness: dict[str, StiffnessOption] = Field(
        description="k_high_pos, k_low_pos (N/m), k_high_rot, k_low_rot (Nm/rad); the plausible range, inclusive"
    )
    session_defaults: dict[str, str] = Field(description="a new session's mode and scenario when unset")
    backends: list[BackendKind] = Field(description="the backends this server offers: mujoco, and fri if configured")
    fri_robot: FriRobot | None = Field(description="the robot over FRI sessions with backend fri run on, or none")
    clinic_timezone: str = Field(description="the clinic's time zone (IANA name) the dashboard shows times in")


def _bounds(pair: tuple[float, float]) -> Bounds:
    return Bounds(low=pair[0], high=pair[1])


@router.get("", response_model=Options)
def read_options(_: CurrentUser, context: ContextDep) -> Options:
    """Names (zone methods, exercise modes, scenarios, tendons, sides) and bounds (range of motion, body size,
    threshold, stiffness) as the server validates them."""
    bounds = {"pos": PLAUSIBLE_STIFFNESS_POS_N_M, "rot": PLAUSIBLE_STIFFNESS_ROT_NM_RAD}
    stiffness = {
        name: StiffnessOption(low=lo, high=hi, default=SessionConfig.model_fields[name].default)
        for name in Stiffness.model_fields
        for lo, hi in [bounds[name.rsplit("_", 1)[1]]]
    }
    return Options(
        zone_methods=list(ZONE_METHODS),
        modes=list(MODES),
        scenarios=list(SCENARIOS),
        tendons=list(TENDONS),
        affected_sides=list(SIDES),
        range_of_motion_deg={name: _bounds(r) for name, r in zip(THESIS_ROM._fields, THESIS_ROM, strict=True)},
        upper_arm_length_m=_bounds(UPPER_ARM_LENGTH_M),
        body_mass_kg=_bounds(BODY_MASS_KG),
        threshold_percent=_bounds(THRESHOLD_PERCENT),
        stiffness=stiffness,
        backends=["mujoco", "fri"] if context.settings.fri_robot else ["mujoco"],
        fri_robot=context.settings.fri_robot,
        clinic_timezone=context.settings.timezone,
        session_defaults={name: SessionBase.model_fields[name].default for name in ("mode", "scenario")},
    )
