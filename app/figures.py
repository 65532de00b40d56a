"""Figures of strain maps and their unsafe zones (matplotlib, headless), as the thesis draws them (Fig. 4, 5):
the combined strain as a colour map over PE (x) and SE (y), the unsafe grid points, and the zone ellipses."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: no display on servers and CI
import matplotlib.pyplot as plt
import numpy as np

from controller.atomic_file import atomic_write
from controller.maps import StrainMapSet
from controller.zones import ZoneSet, unsafe_mask


def threshold_text(threshold: float | Mapping[str, float]) -> str:
    """A threshold as a clinician reads it: "2.4 %", or per tendon "supraspinatus 2 %, infraspinatus 3 %"."""
    if isinstance(threshold, Mapping):
        return ", ".join(f"{tendon.replace('_', ' ')} {value:g} %" for tendon, value in threshold.items())
    return f"{threshold:g} %"


def plot_zones(
    maps: StrainMapSet, zones: ZoneSet, indices: Sequence[int], path: str | os.PathLike[str], title: str = ""
) -> Path:
    """Write a PNG of the maps at `indices` (into maps.ar) with their zones. Atomic: temp file, then rename."""
    path = Path(path)
    n = len(indices)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.0 * cols, 4.2 * rows), squeeze=False, layout="constrained")
    combined = maps.combined()
    mask = unsafe_mask(maps, zones.threshold)
    vmax = float(np.percentile(combined, 99.5))
    image = None
    for ax, i in zip(axes.flat, indices, strict=False):
        extent = (
            maps.pe[0] - maps.pe_step / 2, maps.pe[-1] + maps.pe_step / 2,
            maps.se[0] - maps.se_step / 2, maps.se[-1] + maps.se_step / 2,
        )  # fmt: skip
        image = ax.imshow(
            combined[i].T, origin="lower", extent=extent, cmap="viridis", vmin=0.0, vmax=vmax, aspect="auto"
        )
        PE, SE = np.meshgrid(maps.pe, maps.se, indexing="ij")
        ax.plot(PE[mask[i]], SE[mask[i]], "s", ms=2.0, color="white", alpha=0.6, label="unsafe grid point")
        for e in zones[i]:
            xy = e.boundary(np.linspace(0, 2 * math.pi, 200))
            ax.plot(xy[:, 0], xy[:, 1], color="red", lw=1.4)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_title(f"AR = {maps.ar[i]:g} deg: {len(zones[i])} zone(s)")
        ax.set_xlabel("plane of elevation PE (deg)")
        ax.set_ylabel("shoulder elevation SE (deg)")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    if image is not None:
        fig.colorbar(image, ax=axes, label="max tendon strain (%)", shrink=0.8)
    fig.suptitle(title or f"unsafe zones at threshold {threshold_text(zones.threshold)} ({zones.method})")
    try:
        atomic_write(path, lambda out: fig.savefig(out, dpi=110, format="png"))
    finally:
        plt.close(fig)
    return path
