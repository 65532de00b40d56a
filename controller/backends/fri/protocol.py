"""KUKA FRI 1.15 messages: constants, enums, the two messages and their encoder/decoder.

Written from the protocol facts in ../shared/reference/fri/PROTOCOL.md (field numbers, constants), not from
KUKA's SDK. Decoders accept packed and unpacked repeated doubles (and packed or unpacked repeated enums),
merge a singular message field sent twice (proto2), skip unknown fields, and raise FriDecodeError, never
another exception, for anything else: a datagram over 1500 bytes, a missing required field, a JointValues
without exactly 7 values, a non-finite double, an unknown enum value, a wrong messageIdentifier
(FriIdentifierError). Beyond the .proto's own required fields the decoders also require what a torque
client cannot work without: connectionInfo and the measured positions, torques and external torques of a
monitoring message, the joint position of a command (the protocol sends it in every state).

Encoders validate their input (ValueError: counters beyond uint32, not 7 finite joint values, not 6 finite
wrench values) and write joint values unpacked and the wrench packed, as KUKA's client does (packed=True:
all packed).

Why hand-written and not the `protobuf` package: measured side by side (`python -m bench.fri`, same process,
2-core development machine shared with other work, load average 13-16, 2026-12-14; docs/performance.md),
decoding a monitoring message and encoding its torque answer took 17.6-17.9 us median (decode 11.7 us; 39-42
us when every datagram goes through the general decoder) against 48-63 us (decode 40-61 us) with protobuf 7.37
(upb) building the same validated dataclasses: its C parser takes under 2 us, but reading the fields back into
Python and numpy costs the rest. The decoder learns a robot's layout (_shape: the same fields every cycle, new
values) and then reads only the values; the general decoder handles every other datagram, with the same
result. No generated code or descriptor pool to ship; bench/fri_protobuf.py keeps the protobuf codec, for
the benchmark and as an independent check in the tests.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import IntEnum
from itertools import chain
from typing import TypeVar

import numpy as np

from controller.backends.fri import _wire as w
from controller.backends.fri._shape import Shape, Values, learn
from controller.backends.fri.errors import FriDecodeError, FriIdentifierError

MONITOR_MESSAGE_ID = 0x245142  # 2380098
COMMAND_MESSAGE_ID = 0x34001  # 212993
MAX_DATAGRAM_BYTES = 1500
FRI_JOINTS = 7  # values in every JointValues (the iiwa's joints)
WRENCH_VALUES = 6  # Fx Fy Fz N, tauA tauB tauC Nm
MAX_TRANSFORMATIONS, MAX_IO_VALUES, MAX_NAME_BYTES = 5, 10, 64


class SessionState(IntEnum):
    IDLE = 0
    MONITORING_WAIT = 1
    MONITORING_READY = 2
    COMMANDING_WAIT = 3
    COMMANDING_ACTIVE = 4


class ConnectionQuality(IntEnum):
    POOR = 0
    FAIR = 1
    GOOD = 2
    EXCELLENT = 3


class SafetyState(IntEnum):
    NORMAL = 0
    STOP_LEVEL_0 = 1
    STOP_LEVEL_1 = 2
    STOP_LEVEL_2 = 3


class ClientCommandMode(IntEnum):
    NO_COMMAND_MODE = 0
    POSITION = 1
    WRENCH = 2
    TORQUE = 3


class ControlMode(IntEnum):
    POSITION = 0
    CARTESIAN_IMPEDANCE = 1
    JOINT_IMPEDANCE = 2
    NO_CONTROL = 3


class OperationMode(IntEnum):
    T1 = 0
    T2 = 1
    AUT = 2


class DriveState(IntEnum):
    OFF = 0
    TRANSITIONING = 1
    ACTIVE = 2


class OverlayType(IntEnum):
    NO_OVERLAY = 0
    JOINT = 1
    CARTESIAN = 2


MONITORING_STATES = frozenset({SessionState.MONITORING_WAIT, SessionState.MONITORING_READY})
COMMANDING_STATES = frozenset({SessionState.COMMANDING_WAIT, SessionState.COMMANDING_ACTIVE})


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitoringMessage:
    """Robot -> client, every send period. Joint arrays (7,) read-only float64: rad or Nm as named; None
    where the robot did not send the field. timestamp_s: the robot's clock, s."""

    sequence_counter: int
    reflected_sequence_counter: int
    session_state: SessionState
    quality: ConnectionQuality
    measured_q_rad: np.ndarray
    measured_torque_nm: np.ndarray
    external_torque_nm: np.ndarray
    send_period_ms: int | None = None
    receive_multiplier: int | None = None
    safety_state: SafetyState | None = None
    operation_mode: OperationMode | None = None
    drive_states: tuple[DriveState, ...] = ()
    control_mode: ControlMode | None = None
    client_command_mode: ClientCommandMode | None = None
    commanded_q_rad: np.ndarray | None = None
    commanded_torque_nm: np.ndarray | None = None
    ipo_q_rad: np.ndarray | None = None
    timestamp_s: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class CommandMessage:
    """Client -> robot, the answer to one monitoring message. joint_position_rad (7,) rad (sent in every
    state); joint_torque_nm (7,) Nm in torque mode; wrench (6,) [Fx Fy Fz N, tauA tauB tauC Nm] in wrench mode."""

    sequence_counter: int
    reflected_sequence_counter: int
    joint_position_rad: np.ndarray
    joint_torque_nm: np.ndarray | None = None
    wrench: np.ndarray | None = None


# --- decoding -------------------------------------------------------------------------------------------

E = TypeVar("E", bound=IntEnum)


_MEMBERS: dict[type[IntEnum], dict[int, IntEnum]] = {}


def _enum(kind: type[E], value: int, where: str) -> E:
    members = _MEMBERS.get(kind)
    if members is None:
        members = _MEMBERS[kind] = {m.value: m for m in kind}  # a dict look-up: IntEnum(value) is ~1 us
    member = members.get(value)
    if member is None:
        valid = ", ".join(f"{m.name} {m.value}" for m in kind)
        raise FriDecodeError(f"{where} = {w.as_int32(value)} is not a {kind.__name__} ({valid})")
    return member  # type: ignore[return-value]


def _header(buf: bytes, rng: list[tuple[int, int]] | None, expected_id: int, where: str) -> tuple[int, int]:
    if rng is None:
        raise FriDecodeError(f"{where}: required field header (1) missing")
    if len(rng) == 1:  # the usual header: three varints in order, read directly
        a, b = rng[0]
        v = w.read_three_varints(buf, a, b)
        if v is not None:
            if v[0] != expected_id:
                raise FriIdentifierError(v[0], expected_id)
            return w.as_uint32(v[1], "sequenceCounter"), w.as_uint32(v[2], "reflectedSequenceCounter")
    f = w.Fields(*w.join_ranges(buf, rng), f"{where}.header")
    f.only_varint((1, 2, 3))
    identifier = w.as_uint32(f.required(1, "messageIdentifier"), "messageIdentifier")
    if identifier != expected_id:
        raise FriIdentifierError(identifier, expected_id)
    return (
        w.as_uint32(f.required(2, "sequenceCounter"), "sequenceCounter"),
        w.as_uint32(f.required(3, "reflectedSequenceCounter"), "reflectedSequenceCounter"),
    )


def _vector(buf: bytes, rng: list[tuple[int, int]] | None, count: int, where: str) -> np.ndarray | None:
    if rng is None:
        return None
    if len(rng) == 1:
        return w.read_vector(buf, rng[0][0], rng[0][1], count, where)
    return w.read_vector(*w.join_ranges(buf, rng), count, where)


def _required_vector(buf: bytes, rng: list[tuple[int, int]] | None, count: int, where: str) -> np.ndarray:
    v = _vector(buf, rng, count, where)
    if v is None:
        raise FriDecodeError(f"{where} missing")
    return v


def _check_size(data: bytes) -> None:
    if not isinstance(data, bytes | bytearray | memoryview):
        raise FriDecodeError(f"expected bytes, got {type(data).__name__}")
    if len(data) > MAX_DATAGRAM_BYTES:
        raise FriDecodeError(f"{len(data)} bytes, more than the {MAX_DATAGRAM_BYTES} of one FRI datagram")


def _name(buf: bytes, f: w.Fields, where: str) -> None:
    rng = f.lens.get(1)
    if rng is None:
        raise FriDecodeError(f"{where}: required field name (1) missing")
    a, b = rng[-1]
    if b - a > MAX_NAME_BYTES:
        raise FriDecodeError(f"{where}.name: {b - a} bytes, at most {MAX_NAME_BYTES}")
    try:
        bytes(buf[a:b]).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FriDecodeError(f"{where}.name is not UTF-8") from exc


def _timestamp(buf: bytes, rng: list[tuple[int, int]], where: str) -> float:
    f = w.Fields(*w.join_ranges(buf, rng), where)
    f.only_varint((1, 2))
    sec = w.as_uint32(f.required(1, "sec"), f"{where}.sec")
    nanosec = w.as_uint32(f.required(2, "nanosec"), f"{where}.nanosec")
    if nanosec >= 1_000_000_000:
        raise FriDecodeError(f"{where}.nanosec = {nanosec}, expected below 1e9")
    return sec + nanosec * 1e-9


def _double_field(buf: bytes, f: w.Fields, number: int, where: str) -> None:
    """A singular optional double (trackingPerformance, analogValue): finite if present."""
    pos = f.fixed64.get(number)
    if pos is not None and not math.isfinite(struct.unpack_from("<d", buf, pos)[0]):
        raise FriDecodeError(f"{where}: field {number} is not finite")
    if number in f.lens or number in f.varints:
        raise FriDecodeError(f"{where}: field {number} is not a double")


def _transformations(buf: bytes, rng: list[tuple[int, int]] | None, where: str) -> None:
    for i, (a, b) in enumerate(rng or ()):
        if i >= MAX_TRANSFORMATIONS:
            raise FriDecodeError(f"{where}: more than {MAX_TRANSFORMATIONS} transformations")
        f = w.Fields(buf, a, b, f"{where}[{i}]")
        _name(buf, f, f"{where}[{i}]")
        _vector(buf, f.lens.get(2), 12, f"{where}[{i}].matrix")
        if 3 in f.lens:
            _timestamp(buf, f.lens[3], f"{where}[{i}].timestamp")


_IO_TYPES, _IO_DIRECTIONS = (0, 1, 2), (0, 1)


def _io_values(buf: bytes, rng: list[tuple[int, int]] | None, where: str) -> None:
    for i, (a, b) in enumerate(rng or ()):
        if i >= MAX_IO_VALUES:
            raise FriDecodeError(f"{where}: more than {MAX_IO_VALUES} IO values")
        f = w.Fields(buf, a, b, f"{where}[{i}]")
        f.only_varint((2, 3, 4))
        _name(buf, f, f"{where}[{i}]")
        if w.as_int32(f.required(2, "type")) not in _IO_TYPES:
            raise FriDecodeError(f"{where}[{i}].type = {f.varints[2]} is not a FriIOType (0, 1, 2)")
        if w.as_int32(f.required(3, "direction")) not in _IO_DIRECTIONS:
            raise FriDecodeError(f"{where}[{i}].direction = {f.varints[3]} is not a FriIODirection (0, 1)")
        _double_field(buf, f, 5, f"{where}[{i}]")


def _end_of(buf: bytes, rng: list[tuple[int, int]] | None, where: str) -> None:
    if rng is not None:
        f = w.Fields(*w.join_ranges(buf, rng), where)
        f.only_varint((1,))
        if 2 in f.lens:
            w.Fields(*w.join_ranges(buf, f.lens[2]), f"{where}.messageChecksum").only_varint((1,))


def _drive_states(buf: bytes, f: w.Fields, where: str) -> tuple[DriveState, ...]:
    """robotInfo.driveState (5): unpacked varints, packed, or both."""
    out = [_enum(DriveState, v, f"{where}.driveState") for v in f.repeated]
    for a, b in f.lens.get(5, ()):
        pos = a
        while pos < b:
            value, pos = w.read_varint(buf, pos, b)
            out.append(_enum(DriveState, value, f"{where}.driveState"))
    if len(out) not in (0, FRI_JOINTS):
        raise FriDecodeError(f"{where}: {len(out)} drive states, expected {FRI_JOINTS}")
    return tuple(out)


_Vec = np.ndarray | None


def _monitor_data(
    buf: bytes, start: int, end: int
) -> tuple[np.ndarray, np.ndarray, _Vec, _Vec, np.ndarray, float | None]:
    """monitorData: measured q, measured torque, commanded q, commanded torque, external torque, timestamp."""
    fast = w.read_five_vectors(buf, start, end)  # the usual layout in one struct read, else the general way
    if fast is not None:
        rest = w.Fields(buf, fast[1], end, "monitorData")
        if not any(n in rest.lens for n in (1, 2, 3, 4, 5)):
            v = fast[0]
            ts = _timestamp(buf, rest.lens[15], "monitorData.timestamp") if 15 in rest.lens else None
            _io_values(buf, rest.lens.get(8), "monitorData.readIORequest")
            return v[0], v[1], v[2], v[3], v[4], ts
    m = w.Fields(buf, start, end, "monitorData")
    ml = m.lens
    timestamp = _timestamp(buf, ml[15], "monitorData.timestamp") if 15 in ml else None
    _io_values(buf, ml.get(8), "monitorData.readIORequest")
    return (
        _required_vector(buf, ml.get(1), FRI_JOINTS, "monitorData.measuredJointPosition"),
        _required_vector(buf, ml.get(2), FRI_JOINTS, "monitorData.measuredTorque"),
        _vector(buf, ml.get(3), FRI_JOINTS, "monitorData.commandedJointPosition"),
        _vector(buf, ml.get(4), FRI_JOINTS, "monitorData.commandedTorque"),
        _required_vector(buf, ml.get(5), FRI_JOINTS, "monitorData.externalTorque"),
        timestamp,
    )


_LAYOUTS: dict[int, tuple[Shape, MonitoringMessage]] = {}  # by datagram length: a learnt layout, its message
MAX_LAYOUTS = 16


def decode_monitoring(data: bytes) -> MonitoringMessage:
    """A FRIMonitoringMessage datagram -> MonitoringMessage. FriDecodeError (FriIdentifierError) if invalid.

    A datagram with the layout of one decoded before (_shape: same fields, enums and lengths; new values) is
    read directly, the rest by the general decoder, with the same result (tests/test_fri_protocol.py)."""
    _check_size(data)
    buf = bytes(data)
    known = _LAYOUTS.get(len(buf))
    if known is not None:
        values = known[0].read(buf)
        if values is not None:
            return _from_layout(known[1], values)
    msg = _decode_monitoring(buf)
    shape = learn(buf)
    if shape is not None:
        if len(_LAYOUTS) >= MAX_LAYOUTS:
            _LAYOUTS.clear()
        _LAYOUTS[len(buf)] = (shape, msg)
    return msg


def _from_layout(template: MonitoringMessage, v: Values) -> MonitoringMessage:
    vec = v.vectors
    return MonitoringMessage(
        sequence_counter=v.sequence,
        reflected_sequence_counter=v.reflected,
        session_state=template.session_state,
        quality=template.quality,
        measured_q_rad=vec[3, 1],
        measured_torque_nm=vec[3, 2],
        external_torque_nm=vec[3, 5],
        send_period_ms=template.send_period_ms,
        receive_multiplier=template.receive_multiplier,
        safety_state=template.safety_state,
        operation_mode=template.operation_mode,
        drive_states=template.drive_states,
        control_mode=template.control_mode,
        client_command_mode=template.client_command_mode,
        commanded_q_rad=vec.get((3, 3)),
        commanded_torque_nm=vec.get((3, 4)),
        ipo_q_rad=vec.get((5, 1)),
        timestamp_s=None if v.sec is None else v.sec + (v.nanosec or 0) * 1e-9,
    )


def _decode_monitoring(buf: bytes) -> MonitoringMessage:
    """The general decoder (every layout)."""
    top = w.Fields(buf, 0, len(buf), "FRIMonitoringMessage")
    lens = top.lens
    seq, reflected = _header(buf, lens.get(1), MONITOR_MESSAGE_ID, "FRIMonitoringMessage")

    if 4 not in lens:
        raise FriDecodeError("FRIMonitoringMessage: connectionInfo (4) missing (no session state)")
    c = w.Fields(*w.join_ranges(buf, lens[4]), "connectionInfo")
    c.only_varint((1, 2, 3, 4))
    session_state = _enum(SessionState, c.required(1, "sessionState"), "connectionInfo.sessionState")
    quality = _enum(ConnectionQuality, c.required(2, "quality"), "connectionInfo.quality")
    send_period = c.varints.get(3)
    multiplier = c.varints.get(4)

    safety = operation = control = None
    drives: tuple[DriveState, ...] = ()
    if 2 in lens:
        rb, ra, rz = w.join_ranges(buf, lens[2])
        r = w.Fields(rb, ra, rz, "robotInfo", repeated=5)
        r.only_varint((1, 2, 6, 7))
        if 1 in r.varints and w.as_int32(r.varints[1]) != FRI_JOINTS:
            raise FriDecodeError(f"robotInfo.numberOfJoints = {w.as_int32(r.varints[1])}, expected {FRI_JOINTS}")
        if 2 in r.varints:
            safety = _enum(SafetyState, r.varints[2], "robotInfo.safetyState")
        if 6 in r.varints:
            operation = _enum(OperationMode, r.varints[6], "robotInfo.operationMode")
        if 7 in r.varints:
            control = _enum(ControlMode, r.varints[7], "robotInfo.controlMode")
        drives = _drive_states(rb, r, "robotInfo")

    if 3 not in lens:
        raise FriDecodeError("FRIMonitoringMessage: monitorData (3) missing")
    measured_q, measured_tau, commanded_q, commanded_tau, external_tau, timestamp = _monitor_data(
        *w.join_ranges(buf, lens[3])
    )

    ipo_q = command_mode = None
    if 5 in lens:
        ib, ia, iz = w.join_ranges(buf, lens[5])
        i = w.Fields(ib, ia, iz, "ipoData")
        i.only_varint((10, 11))
        ipo_q = _vector(ib, i.lens.get(1), FRI_JOINTS, "ipoData.jointPosition")
        if 10 in i.varints:
            command_mode = _enum(ClientCommandMode, i.varints[10], "ipoData.clientCommandMode")
        if 11 in i.varints:
            _enum(OverlayType, i.varints[11], "ipoData.overlayType")
        _double_field(ib, i, 12, "ipoData.trackingPerformance")
    _transformations(buf, lens.get(6), "requestedTransformations")
    _end_of(buf, lens.get(15), "endOfMessageData")

    return MonitoringMessage(
        sequence_counter=seq,
        reflected_sequence_counter=reflected,
        session_state=session_state,
        quality=quality,
        measured_q_rad=measured_q,
        measured_torque_nm=measured_tau,
        external_torque_nm=external_tau,
        send_period_ms=None if send_period is None else w.as_uint32(send_period, "sendPeriod"),
        receive_multiplier=None if multiplier is None else w.as_uint32(multiplier, "receiveMultiplier"),
        safety_state=safety,
        operation_mode=operation,
        drive_states=drives,
        control_mode=control,
        client_command_mode=command_mode,
        commanded_q_rad=commanded_q,
        commanded_torque_nm=commanded_tau,
        ipo_q_rad=ipo_q,
        timestamp_s=timestamp,
    )


def decode_command(data: bytes) -> CommandMessage:
    """A FRICommandMessage datagram -> CommandMessage. FriDecodeError (FriIdentifierError) if invalid."""
    _check_size(data)
    buf = bytes(data)
    top = w.Fields(buf, 0, len(buf), "FRICommandMessage")
    seq, reflected = _header(buf, top.lens.get(1), COMMAND_MESSAGE_ID, "FRICommandMessage")
    if 2 not in top.lens:
        raise FriDecodeError("FRICommandMessage: commandData (2) missing (no joint position)")
    cb, ca, cz = w.join_ranges(buf, top.lens[2])
    c = w.Fields(cb, ca, cz, "commandData")
    q = _required_vector(cb, c.lens.get(1), FRI_JOINTS, "commandData.jointPosition")
    wrench = None
    if 2 in c.lens:
        vb, va, vz = w.join_ranges(cb, c.lens[2])
        wrench = _vector(vb, [(va, vz)], WRENCH_VALUES, "commandData.cartesianWrenchFeedForward")
    tau = _vector(cb, c.lens.get(3), FRI_JOINTS, "commandData.jointTorque")
    _transformations(cb, c.lens.get(4), "commandData.commandedTransformations")
    _io_values(cb, c.lens.get(5), "commandData.writeIORequest")
    _end_of(buf, top.lens.get(15), "endOfMessageData")
    return CommandMessage(
        sequence_counter=seq,
        reflected_sequence_counter=reflected,
        joint_position_rad=q,
        joint_torque_nm=tau,
        wrench=wrench,
    )


# --- encoding -------------------------------------------------------------------------------------------


def _u32(value: int, name: str) -> int:
    v = int(value)
    if not 0 <= v <= w.UINT32_MAX or v != value:
        raise ValueError(f"{name} = {value!r} is not a uint32")
    return v


def _values(values: object, count: int, name: str) -> list[float]:
    arr = np.asarray(values, dtype=float)
    out: list[float] = arr.tolist() if arr.shape == (count,) else []
    if len(out) != count or not all(map(math.isfinite, out)):
        raise ValueError(f"{name} must be {count} finite numbers, got {values!r}")
    return out


def _joint_field(number: int, values: object, name: str, packed: bool) -> bytes:
    return w.write_len(number, w.write_doubles(_values(values, FRI_JOINTS, name), packed))


_NINES = (9,) * FRI_JOINTS
_ID_FIELDS = {i: w.write_varint_field(1, i) for i in (MONITOR_MESSAGE_ID, COMMAND_MESSAGE_ID)}


def _header_bytes(identifier: int, seq: int, reflected: int) -> bytes:
    payload = (
        _ID_FIELDS[identifier]
        + b"\x10"
        + w.write_varint(_u32(seq, "sequence_counter"))
        + b"\x18"
        + w.write_varint(_u32(reflected, "reflected_sequence_counter"))
    )
    return b"\x0a" + bytes((len(payload),)) + payload  # at most 17 bytes: a one-byte length


def _finish(out: bytes) -> bytes:
    if len(out) > MAX_DATAGRAM_BYTES:  # cannot happen with 7 joints; a guard against a future field
        raise ValueError(f"encoded message of {len(out)} bytes exceeds {MAX_DATAGRAM_BYTES}")
    return out


# commandData with jointPosition and jointTorque, unpacked: key 0x12, length 130 (varint 0x82 0x01), then per
# field its key and length 63 and 7 x (key 0x09, double)
_TORQUE_COMMAND = struct.Struct("<BBB" + ("BB" + "Bd" * 7) * 2)
_TORQUE_HEAD = ((0x12, 0x82, 0x01, 0x0A, 63), (0x1A, 63))


def encode_command(msg: CommandMessage, *, packed: bool = False) -> bytes:
    """CommandMessage -> FRICommandMessage bytes (joint values unpacked, wrench packed; packed=True: all packed)."""
    head = _header_bytes(COMMAND_MESSAGE_ID, msg.sequence_counter, msg.reflected_sequence_counter)
    if msg.joint_torque_nm is not None and msg.wrench is None and not packed:  # torque mode: one struct
        q = _values(msg.joint_position_rad, FRI_JOINTS, "joint_position_rad")
        tau = _values(msg.joint_torque_nm, FRI_JOINTS, "joint_torque_nm")
        return head + _TORQUE_COMMAND.pack(
            *_TORQUE_HEAD[0],
            *chain.from_iterable(zip(_NINES, q, strict=True)),
            *_TORQUE_HEAD[1],
            *chain.from_iterable(zip(_NINES, tau, strict=True)),
        )
    data = _joint_field(1, msg.joint_position_rad, "joint_position_rad", packed)
    if msg.wrench is not None:
        data += w.write_len(2, w.write_doubles(_values(msg.wrench, WRENCH_VALUES, "wrench"), True))
    if msg.joint_torque_nm is not None:
        data += _joint_field(3, msg.joint_torque_nm, "joint_torque_nm", packed)
    return _finish(head + w.write_len(2, data))


def _enum_field(number: int, value: IntEnum | None, kind: type[IntEnum]) -> bytes:
    if value is None:
        return b""
    return w.write_varint_field(number, kind(value).value)


def encode_monitoring(msg: MonitoringMessage, *, packed: bool = False) -> bytes:
    """MonitoringMessage -> FRIMonitoringMessage bytes (the robot side; joint values unpacked unless packed)."""
    robot = w.write_varint_field(1, FRI_JOINTS) + _enum_field(2, msg.safety_state, SafetyState)
    drives = [DriveState(d).value for d in msg.drive_states]
    if len(drives) not in (0, FRI_JOINTS):
        raise ValueError(f"drive_states must be empty or {FRI_JOINTS}, got {len(drives)}")
    if packed and drives:
        robot += w.write_len(5, bytes(drives))
    else:
        robot += b"".join(w.write_varint_field(5, d) for d in drives)
    robot += _enum_field(6, msg.operation_mode, OperationMode) + _enum_field(7, msg.control_mode, ControlMode)

    monitor = _joint_field(1, msg.measured_q_rad, "measured_q_rad", packed)
    monitor += _joint_field(2, msg.measured_torque_nm, "measured_torque_nm", packed)
    if msg.commanded_q_rad is not None:
        monitor += _joint_field(3, msg.commanded_q_rad, "commanded_q_rad", packed)
    if msg.commanded_torque_nm is not None:
        monitor += _joint_field(4, msg.commanded_torque_nm, "commanded_torque_nm", packed)
    monitor += _joint_field(5, msg.external_torque_nm, "external_torque_nm", packed)
    if msg.timestamp_s is not None:
        t = float(msg.timestamp_s)
        if not (math.isfinite(t) and 0.0 <= t < 2.0**32):
            raise ValueError(f"timestamp_s = {msg.timestamp_s!r} must be finite, in [0, 2**32) s")
        sec = math.floor(t)
        nanosec = min(round((t - sec) * 1e9), 999_999_999)
        monitor += w.write_len(15, w.write_varint_field(1, sec) + w.write_varint_field(2, nanosec))

    connection = _enum_field(1, msg.session_state, SessionState) + _enum_field(2, msg.quality, ConnectionQuality)
    if msg.send_period_ms is not None:
        connection += w.write_varint_field(3, _u32(msg.send_period_ms, "send_period_ms"))
    if msg.receive_multiplier is not None:
        connection += w.write_varint_field(4, _u32(msg.receive_multiplier, "receive_multiplier"))

    out = _header_bytes(MONITOR_MESSAGE_ID, msg.sequence_counter, msg.reflected_sequence_counter)
    out += w.write_len(2, robot) + w.write_len(3, monitor) + w.write_len(4, connection)
    if msg.ipo_q_rad is not None or msg.client_command_mode is not None:
        ipo = b"" if msg.ipo_q_rad is None else _joint_field(1, msg.ipo_q_rad, "ipo_q_rad", packed)
        ipo += _enum_field(10, msg.client_command_mode, ClientCommandMode)
        out += w.write_len(5, ipo)
    return _finish(out)
