"""SessionConfig: everything one control process needs, validated at the boundary (pydantic).

The server writes it as JSON and launches `python -m controller.control --config FILE`; `cuffguard session run`
builds it from its flags and a profile. Units in the field names or docstrings; angles in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Self

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from controller.body_size import BodyMass, UpperArmLength
from controller.control.backend_options import BackendOptions, FriOptions, MujocoOptions
from controller.control.joint_stops import JointStopsConfig
from controller.control.modes import ExerciseMode, ModeName
from controller.control.null_space import NullSpaceConfig
from controller.safety import RangeOfMotion
from controller.zones import ZoneMethod

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vector3 = tuple[Finite, Finite, Finite]
Matrix3 = tuple[Vector3, Vector3, Vector3]
# Cartesian stiffness of the impedance law, (exclusive low, high): the app's session request takes the same bounds
STIFFNESS_POS_N_M = (0.0, 3000.0)
STIFFNESS_ROT_NM_RAD = (0.0, 150.0)
StiffnessPos = Annotated[float, Field(gt=STIFFNESS_POS_N_M[0], le=STIFFNESS_POS_N_M[1], description="N/m")]
StiffnessRot = Annotated[float, Field(gt=STIFFNESS_ROT_NM_RAD[0], le=STIFFNESS_ROT_NM_RAD[1], description="Nm/rad")]


class PatientPlacement(BaseModel):
    """The patient as the controller sees them: the shoulder in the robot base frame and the arm.

    The source of the patient fields the control process needs: the app's patient profile takes their types
    from here, and sends exactly these fields (extra="forbid": a field the app sent and this model did not
    know would otherwise be dropped silently). The brace geometry (controller.robot.brace) fixes where the
    brace sits on the arm, so the shoulder-to-brace distance follows from upper_arm_length_m.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "patient"
    R_base_shoulder: Matrix3
    p_base_shoulder_m: Vector3
    upper_arm_length_m: UpperArmLength
    body_mass_kg: BodyMass

    @classmethod
    def from_profile(cls, profile: Mapping[str, Any], **overrides: Any) -> Self:
        """The placement of a profile file (profiles/demo/patient.json: the clinic's fields too), its fields
        only; overrides replace some (e.g. name)."""
        return cls.model_validate({**{k: profile[k] for k in cls.model_fields if k in profile}, **overrides})

    @field_validator("R_base_shoulder")
    @classmethod
    def _rotation(cls, R: tuple[tuple[float, ...], ...]) -> tuple[tuple[float, ...], ...]:
        M = np.array(R, dtype=float)
        if not np.allclose(M.T @ M, np.eye(3), atol=1e-6) or np.linalg.det(M) < 0:
            raise ValueError("R_base_shoulder must be a rotation matrix (orthonormal, det +1)")
        return R


FRICTION_FIELDS = ("friction_viscous_nm_s_rad", "friction_coulomb_nm")


def _no_friction_term_towards_fri(data: Any) -> Any:
    """Towards a real robot (backend fri) the null-space law's friction term is off unless the config sets it.

    Its defaults are the stand-in's joint friction (controller.robot.description). A real iiwa's friction is its
    own, unidentified here, and its controller compensates part of it: cancelling a friction the joints do not have
    would feed energy into the arm, where friction left uncancelled only resists the self-motion (it cannot push the
    patient's arm further than the self-motion's own reaction). docs/robot.md: identify it before setting it."""
    if not isinstance(data, Mapping):
        return data
    backend = data.get("backend")
    kind = backend.get("kind") if isinstance(backend, Mapping) else getattr(backend, "kind", None)
    if kind != "fri":
        return data
    ns = data.get("null_space")
    given = ns.model_dump(exclude_unset=True) if isinstance(ns, NullSpaceConfig) else dict(ns or {})
    if not set(FRICTION_FIELDS) & given.keys():
        data = {**data, "null_space": {**given, **dict.fromkeys(FRICTION_FIELDS, 0.0)}}
    return data


class SessionConfig(BaseModel):
    """One session of one patient on one robot."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    patient: PatientPlacement
    maps_path: Path  # a cuffguard strain-map file
    threshold: float | dict[str, float] = 2.4  # percent strain: max over tendons, or per tendon
    zone_method: ZoneMethod = "mvee"
    mode: ModeName = "free"
    mode_ar_deg: Finite | None = None  # held AR for fixed_ar
    mode_pe_deg: Finite | None = None  # held PE for fixed_position
    mode_se_deg: Finite | None = None  # held SE for fixed_position
    # the range of motion the clinical protocol allows, (low, high) degrees per angle; None: the thesis's ranges
    rom_ar_deg: tuple[Finite, Finite] | None = None
    rom_pe_deg: tuple[Finite, Finite] | None = None
    rom_se_deg: tuple[Finite, Finite] | None = None
    k_high_pos: StiffnessPos = 800.0  # N/m, unsafe (thesis)
    k_high_rot: StiffnessRot = 30.0  # Nm/rad
    k_low_pos: StiffnessPos = 400.0  # N/m, safe
    k_low_rot: StiffnessRot = 15.0  # Nm/rad
    force_max_n: Annotated[float, Field(gt=0, le=150)] = 60.0  # wrench saturation
    moment_max_nm: Annotated[float, Field(gt=0, le=30)] = 10.0
    torque_limit_fraction: Annotated[float, Field(gt=0, le=1.0)] = 0.5  # of the rated joint torques
    dtau_max_nm_s: Annotated[float, Field(gt=0, le=5000)] = 500.0  # joint-torque rate limit
    offset_rate_deg_s: Annotated[float, Field(gt=0, le=1000)] = 60.0  # guiding-offset rate limit
    # the arm's self-motion: posture, damping, joint-limit and singularity avoidance (controller.control.null_space)
    null_space: NullSpaceConfig = NullSpaceConfig()
    # soft end stops in the last degrees before each joint limit, felt by the patient (controller.control.joint_stops)
    joint_stops: JointStopsConfig = JointStopsConfig()
    # the robot: the MuJoCo stand-in (scenario, seed) or a real one over FRI (controller.control.backend_options)
    backend: BackendOptions = MujocoOptions()
    duration_s: Annotated[float, Field(gt=0, le=4 * 3600)] = 30.0
    rate_hz: Annotated[float, Field(ge=200, le=1000)] = 500.0
    realtime: bool = True
    # SCHED_FIFO priority of the loop in real time (controller.control.scheduling); 0: normal scheduling
    realtime_priority: Annotated[int, Field(ge=0, le=99)] = 50
    log_path: Path
    telemetry_port: Annotated[int, Field(ge=1, le=65535)] | None = None  # UDP on 127.0.0.1
    telemetry_rate_hz: Annotated[float, Field(ge=30, le=200)] = 50.0
    command_port: Annotated[int, Field(ge=0, le=65535)] | None = None  # UDP on 127.0.0.1; 0: any free port
    # the session live in Foxglove (its WebSocket protocol, controller.control.log_live): TCP on 127.0.0.1 at this
    # port, served by the log writer process; None: off (the default)
    foxglove_port: Annotated[int, Field(ge=1, le=65535)] | None = None
    # an already-bound UDP command socket inherited from the launcher (the server): no command is lost at start
    command_fd: Annotated[int, Field(ge=3, le=65535)] | None = None
    hold_s: Annotated[float, Field(ge=0.0, le=10.0)] = 1.0  # safe state: hold with high damping, then stop
    max_consecutive_misses: Annotated[int, Field(ge=1, le=1000)] = 20  # deadline budget (real time)
    # over the last second. 5 %: isolated late ticks (a few ms each) are harmless at these stiffnesses, and a
    # general-purpose machine without real-time priority has them (0.06-2 % measured, docs/performance.md);
    # a stall is caught by max_consecutive_misses (20 ticks: 40 ms at 500 Hz)
    max_miss_fraction: Annotated[float, Field(gt=0, le=1)] = 0.05

    @model_validator(mode="before")
    @classmethod
    def _flat_backend(cls, data: Any) -> Any:
        """Configs written before the backend options were a union (stored sessions, old logs) had
        backend: "mujoco", scenario and seed at the top: read them as MujocoOptions."""
        if isinstance(data, Mapping) and (isinstance(data.get("backend"), str) or {"scenario", "seed"} & data.keys()):
            data = dict(data)
            kind = data.pop("backend", "mujoco")
            flat = {k: data.pop(k) for k in ("scenario", "seed") if k in data}
            data["backend"] = {"kind": kind, **flat}
        return _no_friction_term_towards_fri(data)

    @field_validator("threshold")
    @classmethod
    def _threshold(cls, value: float | dict[str, float]) -> float | dict[str, float]:
        values = value.values() if isinstance(value, dict) else [value]
        if not values or any(not (math.isfinite(v) and 0 <= v <= 100) for v in values):
            raise ValueError("threshold must be finite percent strain in [0, 100] (one number or per tendon)")
        return value

    @model_validator(mode="after")
    def _mode(self) -> SessionConfig:
        self.exercise_mode()  # raises ModeError (a ValueError) when the held angles are missing
        self.rom()  # raises ZoneError (a ValueError) for an empty range
        if isinstance(self.backend, FriOptions):  # the robot's clock sets the period, and it runs in real time
            if not math.isclose(self.rate_hz * self.backend.period_s, 1.0, rel_tol=1e-9):
                raise ValueError(
                    f"rate_hz {self.rate_hz:g} must be 1000 / (send_period_ms x receive_multiplier) ="
                    f" {1.0 / self.backend.period_s:g} Hz on the FRI backend"
                )
            if not self.realtime:
                raise ValueError("realtime must be true on the FRI backend (the robot's clock paces the session)")
        return self

    @model_validator(mode="after")
    def _stiffness_order(self) -> SessionConfig:
        """k_low <= k_high (position and rotation): the law stiffens in an unsafe zone, never softens."""
        for low, high, unit in ((self.k_low_pos, self.k_high_pos, "N/m"), (self.k_low_rot, self.k_high_rot, "Nm/rad")):
            if low > high:
                raise ValueError(f"the safe stiffness {low:g} {unit} must not exceed the unsafe one {high:g} {unit}")
        return self

    def rom(self) -> RangeOfMotion:
        """The range of motion of the session (validated: low < high, finite)."""
        default = RangeOfMotion()
        return RangeOfMotion(
            ar=self.rom_ar_deg or default.ar, pe=self.rom_pe_deg or default.pe, se=self.rom_se_deg or default.se
        ).checked()

    def exercise_mode(self) -> ExerciseMode:
        return ExerciseMode(self.mode, self.mode_ar_deg, self.mode_pe_deg, self.mode_se_deg).checked()

    @property
    def dt(self) -> float:
        """Control period, s."""
        return 1.0 / self.rate_hz
