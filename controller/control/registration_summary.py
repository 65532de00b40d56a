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


def describe(reg: dict[str, Any]) -> list[str]:
    """A registration summary in lines of text (the command line, `cuffguard log summary`)."""
    if reg["fit"] is None:
        return [f"no shoulder fit: {reg['error']}"]
    f = reg["fit"]
    c = ", ".join(f"{v:.4f}" for v in f["centre_m"])
    lines = [
        f"shoulder centre [{c}] m (robot base frame), upper arm {f['radius_m']:.4f} m: {f['verdict'].upper()}",
        f"  residual RMS {1000 * f['rms_m']:.2f} mm (max {1000 * f['max_residual_m']:.2f} mm) over {f['n_points']} "
        f"points; spread {f['spread_deg'][0]:.1f} x {f['spread_deg'][1]:.1f} deg, amplification "
        f"{f['amplification']:.1f}, centre uncertainty {1000 * f['uncertainty_m']:.2f} mm",
    ]
    lines += [f"  {reason}" for reason in f["reasons"]]
    if reg["shoulder_shift_m"] is not None:
        lines.append(
            f"  the profile's shoulder is {1000 * reg['shoulder_shift_m']:.1f} mm from it"
            + (
                f"; the fitted upper arm {1000 * reg['upper_arm_length_change_m']:+.1f} mm against the profile's"
                if reg["upper_arm_length_change_m"] is not None
                else ""
            )
        )
    return lines
