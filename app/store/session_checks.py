"""What a new session must satisfy beyond its request's schema, checked when it is created (each failure an
InvalidInput naming the field, a 422): the patient's stored threshold within the clinical range, the held angles
of its exercise mode within the patient's range of motion, and the start pose within the robot's reach."""

from __future__ import annotations

from typing import Protocol

from pydantic import ValidationError

from app.core.errors import InvalidInput, plain_message
from app.models.patient import RangeOfMotion
from app.models.sessions import SessionCreate
from app.models.threshold import ThresholdBase
from app.store.tables import Patient
from controller.backends.start_pose import check_start_reachable
from controller.control.modes import HELD_ANGLES
from controller.errors import ControllerError


class HeldAngles(Protocol):
    """A session request or a plan: its exercise mode and the angles it holds (deg, None where not given)."""

    @property
    def mode(self) -> str: ...
    @property
    def mode_ar_deg(self) -> float | None: ...
    @property
    def mode_pe_deg(self) -> float | None: ...
    @property
    def mode_se_deg(self) -> float | None: ...


def patient_threshold(patient: Patient) -> ThresholdBase:
    """The patient's current threshold as a session takes it (set before the clinical range, it may be outside)."""
    try:
        return ThresholdBase.model_validate(patient.threshold)
    except ValidationError as exc:
        msg = plain_message(str(exc.errors()[0]["msg"]))
        raise InvalidInput(
            f"threshold: patient {patient.id}'s threshold {patient.threshold} is outside the clinical range ({msg});"
            " set a new one for the patient or give one for this session",
            field="body.threshold",
        ) from exc


def check_held_angles(data: HeldAngles, rom: RangeOfMotion, whose: str = "the patient's range of motion") -> None:
    """The angles `data`'s mode holds (controller.control.modes.HELD_ANGLES: AR for fixed_ar, PE and SE for
    fixed_position) within `rom` (`whose` it is, in words), where they are given. A session request and a therapy
    plan (app/store/plan_checks.py) are checked by this one rule."""
    for angle in HELD_ANGLES.get(data.mode, ()):
        value = getattr(data, f"mode_{angle}_deg")
        allowed = getattr(rom, f"{angle}_deg")
        if value is not None and not allowed.low <= value <= allowed.high:
            raise InvalidInput(
                f"mode_{angle}_deg: the held {angle.upper()} {value:g}° is outside {whose}"
                f" ({allowed.low:g}..{allowed.high:g}°); hold an angle within it, or widen the range first",
                field=f"body.mode_{angle}_deg",
            )


def check_reachable(data: SessionCreate, patient: Patient) -> None:
    """The MuJoCo stand-in's start pose (the scenario's start angles) within the robot's reach with the patient's
    placement: the same inverse kinematics the control process runs when it starts (controller.backends.start_pose)."""
    if data.backend != "mujoco":
        return
    try:
        check_start_reachable(
            patient.R_base_shoulder, patient.p_base_shoulder_m, patient.upper_arm_length_m, data.scenario, data.seed
        )
    except ControllerError as exc:
        raise InvalidInput(
            f"patient {patient.id}: the robot cannot reach the scenario {data.scenario!r}'s start pose with this"
            f" patient's placement: {exc}",
            field="body.patient_id",
        ) from exc
