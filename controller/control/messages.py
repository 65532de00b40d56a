"""Message types of a session: one pydantic model per MCAP channel (its JSON schema is the channel's schema),
reused by the UDP telemetry, the server and the browser. The control loop builds plain dicts of exactly these
fields (pydantic construction per tick would cost more than the rest of the tick); tests/test_control_session.py
(test_logged_messages_match_their_schemas) validates every logged message against its model, so the two cannot
drift apart.

Units: angles in degrees (shoulder) or radians (joints), lengths in m, forces in N, moments and torques in Nm,
times in s unless the field name says otherwise (_ns, _us). Frames: "base" is the robot base frame.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

Vec3 = tuple[float, float, float]
Vec7 = tuple[float, float, float, float, float, float, float]


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class JointState(_Message):
    """Robot joints: positions (rad), velocities (rad/s), commanded and measured torques (Nm)."""

    q: Vec7
    dq: Vec7
    tau_cmd: Vec7
    tau_measured: Vec7


class Pose(_Message):
    """A pose of the arm frame (thesis EE frame, at the elbow) in the base frame: position (m) and
    orientation as a unit quaternion [x, y, z, w]."""

    frame_id: Literal["base"] = "base"
    position: Vec3
    orientation: tuple[float, float, float, float]


class ShoulderAngles(_Message):
    """Actual and reference [AR, PE, SE] in degrees, and the reference before the rate limit."""

    actual: Vec3
    reference: Vec3
    reference_raw: Vec3


class Strain(_Message):
    """Tendon strain (%) at the actual pose, per tendon in the maps' order, and the combined (max) value; the
    threshold in force per tendon (%, that of the zones; added by the log writer, absent in older logs)."""

    tendons: list[float]
    combined: float
    threshold: list[float] = []


class MapSafety(_Message):
    """One adjacent map: index, AR (deg), interpolation weight, its safe point [PE, SE] (deg), unsafe there."""

    index: int
    ar: float
    weight: float
    point: tuple[float, float]
    unsafe: bool


class Safety(_Message):
    """The safety check of this tick: unsafe (high stiffness), outside the range of motion, the adjacent maps,
    and the version of the zone set in force (it increments when zones are swapped in)."""

    unsafe: bool
    outside_rom: bool
    maps: list[MapSafety]
    zones_version: int


class Wrench(_Message):
    """Wrench from the robot on the arm at the arm frame, base frame: impedance (N, Nm), the arm-gravity
    compensation added to it, and whether the impedance wrench was saturated."""

    force: Vec3
    torque: Vec3
    gravity_force: Vec3
    gravity_torque: Vec3
    saturated: bool
    high_stiffness: bool


class ShoulderTorques(_Message):
    """The impedance wrench as generalised shoulder torques [AR, PE, SE] (Nm), thesis B.3 (virtual-work form)."""

    tau: Vec3


class Timing(_Message):
    """Tick duration (us, from reading the state to sending the command), lateness of the tick's end against
    its schedule (us; real time only), and the number of deadline misses so far."""

    tick_us: float
    late_us: float
    deadline_misses: int


class Event(_Message):
    """Something that happened: the loop's scheduling, a mode change, a command, a zone swap, a safe-state entry
    (with its reason)."""

    kind: Literal["start", "scheduling", "mode", "command", "zones", "safe_state", "stop", "warning"]
    state: str
    reason: str
    detail: str = ""


class PatientTruth(_Message):
    """Simulation only, about 50 Hz: the patient's true shoulder angles (deg) and own torques (Nm)."""

    alpha: Vec3
    tau_patient: Vec3


class RobotLinkStatus(_Message):
    """A real robot's link (FRI backend only), about 50 Hz and at every change of its states: the robot's session
    state, connection quality and safety state as FRI names them, the send period (ms), and the counts so far of
    monitoring messages received and lost, duplicate, stale (out of order) and refused datagrams, and answers late
    (sent more than half a period after their message arrived; the latest lateness in us)."""

    session_state: str
    quality: str
    safety_state: str
    send_period_ms: int
    received: int
    lost: int
    duplicates: int
    out_of_order: int
    refused: int
    late_answers: int
    answer_late_us: float


# topic -> model: the session log's channels
CHANNELS: dict[str, type[_Message]] = {
    "/joint_state": JointState,
    "/arm/actual": Pose,
    "/arm/reference": Pose,
    "/shoulder/angles": ShoulderAngles,
    "/strain": Strain,
    "/safety": Safety,
    "/wrench": Wrench,
    "/shoulder/torques": ShoulderTorques,
    "/timing": Timing,
    "/events": Event,
    "/patient/truth": PatientTruth,
    "/robot/link": RobotLinkStatus,
}
