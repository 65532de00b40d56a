"""KUKA FRI 1.15: the wire protocol, the client side, a robot-side emulator (the protocol facts:
../shared/reference/fri/PROTOCOL.md; docs/robot.md).

errors     FriDecodeError (bytes that are not a FRI message), FriIdentifierError, FriFault (the link failed,
           with a machine-readable reason)
protocol   constants, enums, MonitoringMessage / CommandMessage and their encoder/decoder (hand-written)
client     FriClient: the UDP client side (receive with a timeout, answer by session state, counters, stats)
emulator   the robot side over real UDP, backed by the MuJoCo stand-in, with injectable faults
backend    FriBackend: the robot over FRI as a Backend and RobotLink of the control loop (torque mode, faults ->
           BackendError with the reason; the safe state stops commanding); velocity: the joint-velocity estimate
"""

from controller.backends.fri.backend import FriBackend
from controller.backends.fri.errors import FAULT_REASONS, FaultReason, FriDecodeError, FriFault, FriIdentifierError
from controller.backends.fri.protocol import (
    COMMAND_MESSAGE_ID,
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
    decode_command,
    decode_monitoring,
    encode_command,
    encode_monitoring,
)

__all__ = [
    "COMMAND_MESSAGE_ID",
    "FAULT_REASONS",
    "MONITOR_MESSAGE_ID",
    "ClientCommandMode",
    "CommandMessage",
    "ConnectionQuality",
    "ControlMode",
    "DriveState",
    "FaultReason",
    "FriBackend",
    "FriDecodeError",
    "FriFault",
    "FriIdentifierError",
    "MonitoringMessage",
    "OperationMode",
    "SafetyState",
    "SessionState",
    "decode_command",
    "decode_monitoring",
    "encode_command",
    "encode_monitoring",
]
