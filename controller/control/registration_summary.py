"""The outcome of a registration session (mode transparent): the shoulder fit of its elbow path, beside the
placement the session ran with (the profile's shoulder and upper-arm length), for the log's summary.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from controller.registration import RegistrationError, fit_sphere


def registration_summary(
    points_m: np.ndarray,
    profile_shoulder_m: Sequence[float] | np.ndarray | None = None,
    profile_upper_arm_length_m: float | None = None,
) -> dict[str, Any]:
    """points_m (n, 3): the arm frame's origin (the elbow) in the robot base frame at every tick, m.

    {"fit": SphereFit.as_dict() or None, "error": None or why there is no fit (too little motion, ...),
    "measured": what was measured when refused, "profile_shoulder_m", "profile_upper_arm_length_m": the values
    the session ran with, "shoulder_shift_m": |fitted - profile| (None without a fit or a profile), and
    "upper_arm_length_change_m": fitted - profile}.
    """
    out: dict[str, Any] = {
        "fit": None,
        "error": None,
        "measured": {},
        "profile_shoulder_m": None if profile_shoulder_m is None else [float(v) for v in np.ravel(profile_shoulder_m)],
        "profile_upper_arm_length_m": None if profile_upper_arm_length_m is None else float(profile_upper_arm_length_m),
        "shoulder_shift_m": None,
        "upper_arm_length_change_m": None,
    }
    try:
        fit = fit_sphere(np.asarray(points_m, dtype=float).reshape(-1, 3))
    except RegistrationError as exc:
        out["error"], out["measured"] = str(exc), exc.measured
        return out
    out["fit"] = fit.as_dict()
    if out["profile_shoulder_m"] is not None:
        out["shoulder_shift_m"] = float(np.linalg.norm(fit.centre_m - np.array(out["profile_shoulder_m"])))
    if out["profile_upper_arm_length_m"] is not None:
        out["upper_arm_length_change_m"] = fit.radius_m - out["profile_upper_arm_length_m"]
    return out
