"""Exceptions of the controller package.

Every error raised on purpose by controller/ derives from ControllerError, so callers (the CLI, the
server, the control process) can catch one root. Errors are ValueError subclasses where the cause is a
bad value, and they carry what is needed to diagnose it.
"""

from __future__ import annotations


class ControllerError(Exception):
    """Root of all errors raised on purpose by controller/."""


class StrainMapError(ControllerError, ValueError):
    """A strain-map set, or its file, is malformed. The message says what is wrong and what is valid."""


class ZoneError(ControllerError, ValueError):
    """An ellipse or a zone set is malformed, or a threshold is invalid."""


class KinematicsError(ControllerError, ValueError):
    """A shoulder frame, pose or angle is invalid (not a rotation, not finite, out of range)."""


class ImpedanceError(ControllerError, ValueError):
    """A stiffness, damping or wrench input is invalid (not symmetric positive definite, not finite)."""


class BiomechError(ControllerError, ValueError):
    """A musculoskeletal model, its coordinates or muscles, or a strain-map generation request is invalid.

    The message names what is wrong and lists what would be valid (available coordinates, muscles, ...).
    """


class RobotError(ControllerError, ValueError):
    """A robot description, joint vector or pose target is invalid, or a pose is unreachable (IK failed)."""


class BackendError(ControllerError, ValueError):
    """A backend was misconfigured (unknown scenario, bad rate) or given an invalid command (NaN torque)."""


class ArmModelError(ControllerError, ValueError):
    """A patient's arm cannot be modelled from the values given (body mass, upper-arm length, sex out of range)."""
