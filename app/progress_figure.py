"""The progress chart of a patient (matplotlib, headless): session by session, the range covered per angle, the
time guided (by strain zones and at range limits), the peak strain per tendon against the threshold, and the
guidance events. One PNG, for the patient's page and the course report."""

from __future__ import annotations

import io
from zoneinfo import ZoneInfo

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt
import numpy as np

from app.models.progress import ProgressEntry

LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 9}  # beside the axes, off the data
ANGLES = (("AR", "tab:purple", "o"), ("PE", "tab:blue", "s"), ("SE", "tab:orange", "^"))


def progress_png(entries: list[ProgressEntry], title: str, zone: str = "UTC") -> bytes:
    """A PNG of the entries (oldest first), their dates in the clinic's time `zone` (an IANA name); a figure that
    says so when there is none."""
    fig, axes = plt.subplots(4, 1, figsize=(10.0, 10.5), sharex=True, layout="constrained")
    try:
        if not entries:
            for ax in axes:
                ax.set_axis_off()
            axes[0].text(0.5, 0.5, "no ended session yet", ha="center", va="center", fontsize=16)
        else:
            _draw(axes, entries, ZoneInfo(zone))
        fig.suptitle(title, fontsize=14)
        out = io.BytesIO()
        fig.savefig(out, dpi=100, format="png")
        return out.getvalue()
    finally:
        plt.close(fig)


def _draw(axes: np.ndarray, entries: list[ProgressEntry], zone: ZoneInfo) -> None:
    x = np.arange(len(entries))
    labels = [f"{e.date.astimezone(zone):%d %b}\n#{e.session_id}" for e in entries]
    ax = axes[0]
    for k, (angle, colour, marker) in enumerate(ANGLES):
        for i, e in enumerate(entries):
            lo_hi = e.range_covered_deg.get(angle)
            if lo_hi:
                ax.plot([i + (k - 1) * 0.12] * 2, lo_hi, color=colour, lw=4, solid_capstyle="butt",
                        label=angle if i == 0 else None)  # fmt: skip
                ax.plot([i + (k - 1) * 0.12] * 2, lo_hi, marker, color=colour, ms=5)
    ax.set_ylabel("range covered (deg)")
    ax.legend(**LEGEND)
    ax = axes[1]
    zones = np.array([e.time_guided_by_zones_s if e.time_guided_by_zones_s is not None else e.time_guided_s
                      for e in entries])  # fmt: skip
    limits = np.array([e.time_at_range_limits_s or 0.0 for e in entries])
    ax.bar(x, zones, color="tab:red", label="by strain zones")
    ax.bar(x, limits, bottom=zones, color="tab:gray", label="at range limits")
    ax.set_ylabel("time guided (s)")
    ax.legend(**LEGEND)
    ax = axes[2]
    tendons = sorted({t for e in entries for t in e.peak_strain_by_tendon_percent})
    for tendon in tendons:
        values = [e.peak_strain_by_tendon_percent.get(tendon, np.nan) for e in entries]
        ax.plot(x, values, "o-", label=tendon.replace("_", " "))
    if not tendons:
        ax.plot(x, [e.peak_strain_percent for e in entries], "o-", color="k", label="any tendon")
    thresholds = [e.threshold_percent if e.threshold_percent is not None else np.nan for e in entries]
    ax.step(x, thresholds, where="mid", color="k", ls="--", label="threshold")
    ax.set_ylabel("peak strain (%)")
    ax.set_ylim(bottom=0.0)
    ax.legend(**LEGEND)
    ax = axes[3]
    ax.bar(x - 0.2, [e.guidance_events for e in entries], width=0.4, label="zone entries")
    ax.bar(x + 0.2, [e.guided_exits for e in entries], width=0.4, label="guided exits")
    ax.set_ylabel("guidance events")
    ax.legend(**LEGEND)
    ax.set_xticks(x, labels)
    for ax in axes:
        ax.grid(alpha=0.3)
