"""Domain errors of the service. Raised by the store and the services; translated to HTTP at the edge
(app/api/errors.py) and nowhere else. Each carries a message that says what is wrong and what is valid."""

from __future__ import annotations


class ServiceError(Exception):
    """Root of the service's deliberate errors."""

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field  # the input at fault, if one is, as a location: "body.name", "query.threshold"


class NotFound(ServiceError):
    """The patient, map set or user does not exist (or is not visible to the caller)."""


class Conflict(ServiceError):
    """The request conflicts with the state (a username taken, maps in use by a session)."""


class InvalidInput(ServiceError):
    """An input passed the schema but is invalid in context (a malformed strain-map file, a bad threshold)."""


class TooLarge(ServiceError):
    """An upload is larger than the server accepts."""


class NotAuthenticated(ServiceError):
    """No credentials, bad credentials, or an expired or invalid token."""


class Forbidden(ServiceError):
    """The caller's role may not do this."""


class TooManyRequests(ServiceError):
    """Too many attempts (logins): try again after retry_after_s seconds (HTTP 429 with Retry-After)."""

    def __init__(self, message: str, retry_after_s: float) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


def plain_message(msg: str) -> str:
    """Pydantic's message without its "Value error, " / "Assertion failed, " prefix (a clinician reads these)."""
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            return msg[len(prefix) :]
    return msg
