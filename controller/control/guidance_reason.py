"""Why the arm is guided: a strain zone (with the tendon most over its threshold) or a range-of-motion limit
(with the angle and the side), for the live telemetry and the clinician's screen.

The safety field says only "unsafe" (a zone on an adjacent map, or outside the range of motion); a clinician
needs to know which. A zone is an ellipse around high-strain grid points and does not remember its tendon, so
the tendon named is the one whose strain at the pose is highest relative to its own threshold (the one that
makes the pose unsafe when the pose's own strain is above the threshold; near a zone's edge, where the
ellipse covers poses just below it, the one closest to its threshold).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from controller.safety import RangeOfMotion, SafetyReference

ANGLES = ("AR", "PE", "SE")


def range_limits(alpha_deg: Sequence[float], rom: RangeOfMotion) -> list[dict[str, Any]]:
    """The range-of-motion limits alpha = [AR, PE, SE] (deg) is beyond: angle, side (low/high), limit (deg)."""
    out: list[dict[str, Any]] = []
    for name, value, (low, high) in zip(ANGLES, alpha_deg, rom, strict=True):
        if value < low:
            out.append({"angle": name, "side": "low", "limit_deg": float(low)})
        elif value > high:
            out.append({"angle": name, "side": "high", "limit_deg": float(high)})
    return out


def tendon_thresholds(threshold: float | Mapping[str, float], tendons: Sequence[str]) -> list[float | None]:
    """Each tendon's threshold (%) in the order of `tendons`: a per-tendon threshold names the tendons that
    count (controller.zones.unsafe_mask), the others get None (never unsafe); one number applies to all."""
    if isinstance(threshold, Mapping):
        return [float(threshold[t]) if t in threshold else None for t in tendons]
    return [float(threshold)] * len(tendons)


def tendon_over(
    strain_pct: np.ndarray, tendons: Sequence[str], threshold: float | Mapping[str, float]
) -> tuple[str, float, float]:
    """(tendon, its strain %, its threshold %) of the tendon with the highest strain / threshold ratio (the
    tendons that count: tendon_thresholds)."""
    limits = np.array([np.inf if v is None else v for v in tendon_thresholds(threshold, tendons)])
    k = int(np.argmax(np.asarray(strain_pct, dtype=float) / limits))
    return tendons[k], float(strain_pct[k]), float(limits[k])


def guidance_reason(
    safety: SafetyReference,
    alpha_deg: Sequence[float],
    rom: RangeOfMotion,
    strain_pct: np.ndarray,
    tendons: Sequence[str],
    threshold: float | Mapping[str, float],
) -> dict[str, Any] | None:
    """None when safe; else {"zone": bool, "tendon", "tendon_strain_percent", "tendon_threshold_percent" (when
    in a zone), "range": [limits passed] (range_limits)}. Both can hold at once."""
    if not safety.unsafe:
        return None
    in_zone = any(m.unsafe and m.weight > 0.0 for m in safety.maps)
    reason: dict[str, Any] = {"zone": in_zone, "range": range_limits(alpha_deg, rom) if safety.outside_rom else []}
    if in_zone:
        tendon, strain, limit = tendon_over(strain_pct, tendons, threshold)
        reason |= {"tendon": tendon, "tendon_strain_percent": strain, "tendon_threshold_percent": limit}
    return reason
