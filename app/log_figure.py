"""The thesis-style figure of a session (Balvert 2022, Figs. 8-10): the strain map the patient was on most with
the path and the zones, then strain over time (unsafe intervals shaded), actual and reference angles, their
errors, and the shoulder torques."""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt
import numpy as np

from controller.atomic_file import atomic_write
from controller.control.log_reader import LogReadError, SessionLogData
from controller.maps import StrainMapSet
from controller.zones import ZoneSet

NAMES = ("AR", "PE", "SE")
COLOURS = ("tab:purple", "tab:blue", "tab:orange")


def _maps_if_same(meta: dict[str, str]) -> StrainMapSet | None:
    """The session's strain maps, if the file is still there and unchanged (its hash is in the log)."""
    path = Path(meta.get("maps_path", ""))
    if not path.is_file():
        return None
    if hashlib.sha256(path.read_bytes()).hexdigest() != meta.get("maps_sha256"):
        return None
    return StrainMapSet.load(path)


def _shade(ax: plt.Axes, t: np.ndarray, unsafe: np.ndarray) -> None:
    edges = np.flatnonzero(np.diff(np.concatenate(([0], unsafe.astype(int), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=False):
        ax.axvspan(t[start], t[min(stop, len(t) - 1)], color="0.85", lw=0)


def plot_session(data: SessionLogData, path: str | os.PathLike[str]) -> Path:
    """Write the figure of a session log as PNG (atomically)."""
    meta = data.metadata.get("session", {})
    t = data.times_s("/shoulder/angles")
    if len(t) < 2:
        raise LogReadError(f"{data.path} has fewer than two ticks of shoulder angles: nothing to plot")
    actual = data.field("/shoulder/angles", "actual")
    reference = data.field("/shoulder/angles", "reference")
    unsafe = np.array([m["unsafe"] for _, m in data.messages["/safety"]], dtype=bool)[: len(t)]
    strain = data.field("/strain", "combined")[: len(t)]
    tau = data.field("/shoulder/torques", "tau")[: len(t)]
    map_index = np.array([m["maps"][0]["index"] if m["maps"][0]["weight"] >= 0.5 else m["maps"][1]["index"]
                          for _, m in data.messages["/safety"]])[: len(t)]  # fmt: skip
    # the map the patient was unsafe on most (else the one visited most): where the guidance happened
    most = int(np.bincount(map_index[unsafe] if unsafe.any() else map_index).argmax())
    fig = plt.figure(figsize=(10, 13), layout="constrained")
    grid = fig.add_gridspec(6, 1, height_ratios=[2.2, 1, 1, 1, 1, 0.05])
    ax_map = fig.add_subplot(grid[0])
    maps = _maps_if_same(meta)
    zones = (
        ZoneSet.from_json(data.attachments["zones-v1.json"].decode()) if "zones-v1.json" in data.attachments else None
    )
    if maps is not None:
        step_pe, step_se = maps.pe_step, maps.se_step
        extent = (
            maps.pe[0] - step_pe / 2,
            maps.pe[-1] + step_pe / 2,
            maps.se[0] - step_se / 2,
            maps.se[-1] + step_se / 2,
        )
        image = ax_map.imshow(maps.combined()[most].T, origin="lower", extent=extent, aspect="auto", cmap="viridis")
        fig.colorbar(image, ax=ax_map, label="max tendon strain (%)")
    if zones is not None:
        for e in zones[most]:
            xy = e.boundary(np.linspace(0, 2 * math.pi, 200))
            ax_map.fill(xy[:, 0], xy[:, 1], color="0.5", alpha=0.45, lw=1.2, ec="0.2")
        ar_most = zones.ar[most]
    else:
        ar_most = float("nan")
    ax_map.scatter(actual[:, 1], actual[:, 2], c=t, cmap="Blues", s=3, label="path")
    ax_map.set(xlabel="plane of elevation PE (deg)", ylabel="shoulder elevation SE (deg)",
               title=f"{meta.get('profile', '')} {meta.get('scenario', '')}: map AR = {ar_most:g} deg "
                     f"(where unsafe most), zones at {meta.get('threshold', '')} %")  # fmt: skip
    if maps is None:
        ax_map.set(xlim=(-20, 160), ylim=(0, 144))
    axes = [fig.add_subplot(grid[k]) for k in range(1, 5)]
    for ax in axes:
        _shade(ax, t, unsafe)
    axes[0].plot(t, strain, color="k", lw=1)
    axes[0].set_ylabel("strain (%)")
    for k in range(3):
        axes[1].plot(t, actual[:, k], color=COLOURS[k], lw=1.2, label=f"{NAMES[k]} actual")
        axes[1].plot(t, reference[:, k], color=COLOURS[k], lw=1.2, ls=":", label=f"{NAMES[k]} reference")
        axes[2].plot(t, reference[:, k] - actual[:, k], color=COLOURS[k], lw=1.2, label=f"{NAMES[k]}")
        axes[3].plot(t, tau[:, k], color=COLOURS[k], lw=1.2, label=f"tau {NAMES[k]}")
    axes[1].set_ylabel("angles (deg)")
    axes[2].set_ylabel("reference - actual (deg)")
    axes[3].set_ylabel("shoulder torque (Nm)")
    axes[3].set_xlabel("time (s); grey: unsafe on an adjacent map")
    for ax in axes[1:]:
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    atomic_write(path, lambda f: fig.savefig(f, dpi=100, format="png"))
    plt.close(fig)
    return Path(path)
