"""Errors of the FRI package: one for bytes that are not a valid FRI message, one for a link that failed."""

from __future__ import annotations

from typing import Literal, get_args

from controller.errors import ControllerError

FaultReason = Literal[
    "timeout",  # no accepted monitoring message within the client's timeout
    "wrong_identifier",  # a datagram with another messageIdentifier ("incompatible IDs")
    "undecodable",  # a datagram that is not a valid FRI monitoring message
    "out_of_order",  # more stale (older) datagrams in a row than the tolerance
    "lost",  # more monitoring messages missing in one gap than the tolerance
    "closed",  # the client was closed
]
FAULT_REASONS: tuple[str, ...] = get_args(FaultReason)


class FriDecodeError(ControllerError, ValueError):
    """Bytes that are not a valid FRI message; the message says what is wrong (field, value, valid range)."""


class FriIdentifierError(FriDecodeError):
    """A well-formed header with another messageIdentifier than expected (`identifier`, `expected`)."""

    def __init__(self, identifier: int, expected: int) -> None:
        super().__init__(f"messageIdentifier {identifier:#x}, expected {expected:#x} (incompatible IDs)")
        self.identifier = identifier
        self.expected = expected


class FriFault(ControllerError, RuntimeError):
    """The FRI link failed. `reason` is one of FAULT_REASONS (machine-readable); str() says what happened."""

    def __init__(self, reason: FaultReason, message: str) -> None:
        super().__init__(message)
        self.reason: FaultReason = reason
