"""The FRI messages with the `protobuf` package: a proto2 schema written from PROTOCOL.md's field table, built
as a runtime descriptor (no generated code, no protoc), and a decoder/encoder to the same dataclasses as
controller.backends.fri.protocol. It exists to be measured against the hand-written codec (bench.fri) and
to cross-check it (tests/test_fri_protocol.py); the product uses the hand-written one.
"""

from __future__ import annotations

import math
from typing import Any

import google.protobuf
import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError, Message

from controller.backends.fri.errors import FriDecodeError, FriIdentifierError
from controller.backends.fri.protocol import (
    COMMAND_MESSAGE_ID,
    FRI_JOINTS,
    MAX_DATAGRAM_BYTES,
    MONITOR_MESSAGE_ID,
    ClientCommandMode,
    CommandMessage,
    ConnectionQuality,
    ControlMode,
    DriveState,
    MonitoringMessage,
    OperationMode,
    SafetyState,
    SessionState,
)

_F = descriptor_pb2.FieldDescriptorProto
OPT, REQ, REP = _F.LABEL_OPTIONAL, _F.LABEL_REQUIRED, _F.LABEL_REPEATED
U32, I32, U64, DBL, STR = _F.TYPE_UINT32, _F.TYPE_INT32, _F.TYPE_UINT64, _F.TYPE_DOUBLE, _F.TYPE_STRING
MSG, ENUM = _F.TYPE_MESSAGE, _F.TYPE_ENUM

# (field number, name, label, type, type name for MSG/ENUM); from PROTOCOL.md's table
_MESSAGES: dict[str, list[tuple[int, str, int, int, str]]] = {
    "MessageHeader": [
        (1, "messageIdentifier", REQ, U32, ""),
        (2, "sequenceCounter", REQ, U32, ""),
        (3, "reflectedSequenceCounter", REQ, U32, ""),
    ],
    "ConnectionInfo": [
        (1, "sessionState", REQ, ENUM, "FRISessionState"),
        (2, "quality", REQ, ENUM, "FRIConnectionQuality"),
        (3, "sendPeriod", OPT, U32, ""),
        (4, "receiveMultiplier", OPT, U32, ""),
    ],
    "RobotInfo": [
        (1, "numberOfJoints", OPT, I32, ""),
        (2, "safetyState", OPT, ENUM, "SafetyState"),
        (5, "driveState", REP, ENUM, "DriveState"),
        (6, "operationMode", OPT, ENUM, "OperationMode"),
        (7, "controlMode", OPT, ENUM, "ControlMode"),
    ],
    "JointValues": [(1, "value", REP, DBL, "")],
    "TimeStamp": [(1, "sec", REQ, U32, ""), (2, "nanosec", REQ, U32, "")],
    "CartesianVector": [(1, "element", REP, DBL, "")],
    "Checksum": [(1, "crc32", OPT, I32, "")],
    "MessageEndOf": [(1, "messageLength", OPT, I32, ""), (2, "messageChecksum", OPT, MSG, "Checksum")],
    "Transformation": [
        (1, "name", REQ, STR, ""),
        (2, "matrix", REP, DBL, ""),
        (3, "timestamp", OPT, MSG, "TimeStamp"),
    ],
    "FriIOValue": [
        (1, "name", REQ, STR, ""),
        (2, "type", REQ, ENUM, "FriIOType"),
        (3, "direction", REQ, ENUM, "FriIODirection"),
        (4, "digitalValue", OPT, U64, ""),
        (5, "analogValue", OPT, DBL, ""),
    ],
    "MessageMonitorData": [
        (1, "measuredJointPosition", OPT, MSG, "JointValues"),
        (2, "measuredTorque", OPT, MSG, "JointValues"),
        (3, "commandedJointPosition", OPT, MSG, "JointValues"),
        (4, "commandedTorque", OPT, MSG, "JointValues"),
        (5, "externalTorque", OPT, MSG, "JointValues"),
        (8, "readIORequest", REP, MSG, "FriIOValue"),
        (15, "timestamp", OPT, MSG, "TimeStamp"),
    ],
    "MessageIpoData": [
        (1, "jointPosition", OPT, MSG, "JointValues"),
        (10, "clientCommandMode", OPT, ENUM, "ClientCommandMode"),
        (11, "overlayType", OPT, ENUM, "OverlayType"),
        (12, "trackingPerformance", OPT, DBL, ""),
    ],
    "FRIMonitoringMessage": [
        (1, "header", REQ, MSG, "MessageHeader"),
        (2, "robotInfo", OPT, MSG, "RobotInfo"),
        (3, "monitorData", OPT, MSG, "MessageMonitorData"),
        (4, "connectionInfo", OPT, MSG, "ConnectionInfo"),
        (5, "ipoData", OPT, MSG, "MessageIpoData"),
        (6, "requestedTransformations", REP, MSG, "Transformation"),
        (15, "endOfMessageData", OPT, MSG, "MessageEndOf"),
    ],
    "MessageCommandData": [
        (1, "jointPosition", OPT, MSG, "JointValues"),
        (2, "cartesianWrenchFeedForward", OPT, MSG, "CartesianVector"),
        (3, "jointTorque", OPT, MSG, "JointValues"),
        (4, "commandedTransformations", REP, MSG, "Transformation"),
        (5, "writeIORequest", REP, MSG, "FriIOValue"),
    ],
    "FRICommandMessage": [
        (1, "header", REQ, MSG, "MessageHeader"),
        (2, "commandData", OPT, MSG, "MessageCommandData"),
        (15, "endOfMessageData", OPT, MSG, "MessageEndOf"),
    ],
}
_ENUMS: dict[str, dict[str, int]] = {
    name: {m.name: m.value for m in kind}
    for name, kind in (
        ("FRISessionState", SessionState),
        ("FRIConnectionQuality", ConnectionQuality),
        ("SafetyState", SafetyState),
        ("ClientCommandMode", ClientCommandMode),
        ("ControlMode", ControlMode),
        ("OperationMode", OperationMode),
        ("DriveState", DriveState),
    )
} | {
    "OverlayType": {"NO_OVERLAY": 0, "JOINT": 1, "CARTESIAN": 2},
    "FriIOType": {"BOOLEAN": 0, "DIGITAL": 1, "ANALOG": 2},
    "FriIODirection": {"INPUT": 0, "OUTPUT": 1},
}
PACKAGE = "cuffguard_fri"


def _build() -> dict[str, type[Message]]:
    fdp = descriptor_pb2.FileDescriptorProto(name="cuffguard_fri.proto", package=PACKAGE, syntax="proto2")
    for name, members in _ENUMS.items():
        e = fdp.enum_type.add(name=name)
        for member, number in members.items():
            e.value.add(name=f"{name}_{member}", number=number)  # proto enum values share the package scope
    for name, fields in _MESSAGES.items():
        m = fdp.message_type.add(name=name)
        for number, fname, label, ftype, tname in fields:
            f = m.field.add(name=fname, number=number, label=label, type=ftype)
            if tname:
                f.type_name = f".{PACKAGE}.{tname}"
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return {n: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{PACKAGE}.{n}")) for n in _MESSAGES}


CLASSES = _build()
FRIMonitoringMessage = CLASSES["FRIMonitoringMessage"]
FRICommandMessage = CLASSES["FRICommandMessage"]


def _vector(jv: Any, count: int, where: str) -> np.ndarray:
    values = jv.value if hasattr(jv, "value") else jv.element
    if len(values) != count:
        raise FriDecodeError(f"{where}: {len(values)} values, expected exactly {count}")
    arr = np.array(values, dtype=float)
    if not np.isfinite(arr).all():
        raise FriDecodeError(f"{where}: a value is not finite")
    arr.flags.writeable = False
    return arr


def _opt_vector(parent: Any, field: str, count: int) -> np.ndarray | None:
    return _vector(getattr(parent, field), count, field) if parent.HasField(field) else None


def _parse(cls: type[Message], data: bytes, expected_id: int) -> Any:
    if len(data) > MAX_DATAGRAM_BYTES:
        raise FriDecodeError(f"{len(data)} bytes, more than {MAX_DATAGRAM_BYTES}")
    msg = cls()
    try:
        msg.ParseFromString(data)  # raises on missing required fields (proto2)
    except DecodeError as exc:
        raise FriDecodeError(str(exc)) from exc
    if msg.header.messageIdentifier != expected_id:
        raise FriIdentifierError(msg.header.messageIdentifier, expected_id)
    return msg


def decode_monitoring(data: bytes) -> MonitoringMessage:
    """As protocol.decode_monitoring, with the protobuf package (same checks on the fields it uses)."""
    msg = _parse(FRIMonitoringMessage, data, MONITOR_MESSAGE_ID)
    if not msg.HasField("connectionInfo") or not msg.HasField("monitorData"):
        raise FriDecodeError("connectionInfo or monitorData missing")
    c, r, m, i = msg.connectionInfo, msg.robotInfo, msg.monitorData, msg.ipoData
    for field in ("measuredJointPosition", "measuredTorque", "externalTorque"):
        if not m.HasField(field):
            raise FriDecodeError(f"monitorData.{field} missing")
    if r.HasField("numberOfJoints") and r.numberOfJoints != FRI_JOINTS:
        raise FriDecodeError(f"robotInfo.numberOfJoints = {r.numberOfJoints}")
    if len(r.driveState) not in (0, FRI_JOINTS):
        raise FriDecodeError(f"{len(r.driveState)} drive states")
    if i.HasField("trackingPerformance") and not math.isfinite(i.trackingPerformance):
        raise FriDecodeError("trackingPerformance is not finite")
    ts = m.timestamp
    if m.HasField("timestamp") and ts.nanosec >= 1_000_000_000:
        raise FriDecodeError("timestamp.nanosec >= 1e9")
    return MonitoringMessage(
        sequence_counter=msg.header.sequenceCounter,
        reflected_sequence_counter=msg.header.reflectedSequenceCounter,
        session_state=SessionState(c.sessionState),
        quality=ConnectionQuality(c.quality),
        measured_q_rad=_vector(m.measuredJointPosition, FRI_JOINTS, "measuredJointPosition"),
        measured_torque_nm=_vector(m.measuredTorque, FRI_JOINTS, "measuredTorque"),
        external_torque_nm=_vector(m.externalTorque, FRI_JOINTS, "externalTorque"),
        send_period_ms=c.sendPeriod if c.HasField("sendPeriod") else None,
        receive_multiplier=c.receiveMultiplier if c.HasField("receiveMultiplier") else None,
        safety_state=SafetyState(r.safetyState) if r.HasField("safetyState") else None,
        operation_mode=OperationMode(r.operationMode) if r.HasField("operationMode") else None,
        drive_states=tuple(DriveState(d) for d in r.driveState),
        control_mode=ControlMode(r.controlMode) if r.HasField("controlMode") else None,
        client_command_mode=ClientCommandMode(i.clientCommandMode) if i.HasField("clientCommandMode") else None,
        commanded_q_rad=_opt_vector(m, "commandedJointPosition", FRI_JOINTS),
        commanded_torque_nm=_opt_vector(m, "commandedTorque", FRI_JOINTS),
        ipo_q_rad=_opt_vector(i, "jointPosition", FRI_JOINTS),
        timestamp_s=ts.sec + ts.nanosec * 1e-9 if m.HasField("timestamp") else None,
    )


def decode_command(data: bytes) -> CommandMessage:
    """As protocol.decode_command, with the protobuf package."""
    msg = _parse(FRICommandMessage, data, COMMAND_MESSAGE_ID)
    d = msg.commandData
    if not d.HasField("jointPosition"):
        raise FriDecodeError("commandData.jointPosition missing")
    return CommandMessage(
        sequence_counter=msg.header.sequenceCounter,
        reflected_sequence_counter=msg.header.reflectedSequenceCounter,
        joint_position_rad=_vector(d.jointPosition, FRI_JOINTS, "jointPosition"),
        joint_torque_nm=_opt_vector(d, "jointTorque", FRI_JOINTS),
        wrench=_opt_vector(d, "cartesianWrenchFeedForward", 6),
    )


def _set(jv: Any, values: np.ndarray, count: int, name: str) -> None:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (count,) or not np.isfinite(arr).all():
        raise ValueError(f"{name} must be {count} finite numbers")
    (jv.value if hasattr(jv, "value") else jv.element).extend(arr.tolist())


def encode_command(msg: CommandMessage) -> bytes:
    """As protocol.encode_command (the protobuf package writes proto2 repeated doubles unpacked)."""
    out = FRICommandMessage()
    h = out.header
    h.messageIdentifier = COMMAND_MESSAGE_ID
    h.sequenceCounter = msg.sequence_counter
    h.reflectedSequenceCounter = msg.reflected_sequence_counter
    _set(out.commandData.jointPosition, msg.joint_position_rad, FRI_JOINTS, "joint_position_rad")
    if msg.joint_torque_nm is not None:
        _set(out.commandData.jointTorque, msg.joint_torque_nm, FRI_JOINTS, "joint_torque_nm")
    if msg.wrench is not None:
        _set(out.commandData.cartesianWrenchFeedForward, msg.wrench, 6, "wrench")
    data: bytes = out.SerializeToString()
    return data


def protobuf_version() -> str:
    """The protobuf package's version and its implementation (upb, cpp or python)."""
    from google.protobuf.internal import api_implementation

    return f"{google.protobuf.__version__} ({api_implementation.Type()})"
