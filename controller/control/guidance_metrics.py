"""Guidance in figures: zone entries and exits, time guided, depth past the safe reference, guiding torques.

From a session's per-tick arrays (the log's /safety, /shoulder/angles and /shoulder/torques):

- an entry is a tick where the safety check turns unsafe (either adjacent map) after a safe one, an exit the
  tick where it turns safe again; an episode runs from its entry to its exit (one still open at the end of the
  log has no exit); time guided is the time spent unsafe, split into the time at a range-of-motion limit
  (outside the range, in a zone or not) and the time in strain zones only (inside the range);
- the depth past the safe reference on an unsafe tick is how far the arm is from the field's safe reference
  (reference_raw, before the offset smoothing): the angle between the two directions of the upper arm, in
  degrees (the arm's actual rotation, whatever the elevation), and, beside it, the Euclidean distance of
  [PE, SE] on the map (the map's degrees, which stretch PE near SE 0); AR is left out, being the angle that is
  held (fixed_ar) or free (the field moves only PE and SE);
- the guiding torque is the impedance wrench as shoulder torques [tau_AR, tau_PE, tau_SE] (Nm): its largest
  norm and its largest change from one tick to the next (norm).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np


class GuidanceFigures(NamedTuple):
    """entries, exits; time_guided_s; episodes_s: each closed episode's length (entry to safe again), s;
    deepest_deg (arm direction) and deepest_map_deg ([PE, SE]); peak_torque_nm, max_torque_step_nm;
    time_in_zones_s (unsafe inside the range of motion) and time_at_range_limits_s (outside it), None for a log
    that does not say which."""

    entries: int
    exits: int
    time_guided_s: float
    episodes_s: tuple[float, ...]
    first_entry_s: float | None
    first_exit_s: float | None
    deepest_deg: float
    deepest_map_deg: float
    peak_torque_nm: float
    max_torque_step_nm: float
    time_in_zones_s: float | None = None
    time_at_range_limits_s: float | None = None

    def as_dict(self) -> dict[str, object]:
        d = self._asdict()
        d["episodes_s"] = list(self.episodes_s)
        d["max_return_s"] = max(self.episodes_s) if self.episodes_s else None
        return d


def arm_direction(pe_se_deg: np.ndarray) -> np.ndarray:
    """(n, 3) unit directions of the upper arm for (n, 2) [PE, SE] deg: SE from straight down, PE about vertical."""
    a = np.radians(np.asarray(pe_se_deg, dtype=float))
    pe, se = a[:, 0], a[:, 1]
    return np.stack([np.sin(se) * np.cos(pe), np.sin(se) * np.sin(pe), -np.cos(se)], axis=1)


def depth_deg(actual_deg: np.ndarray, reference_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((n,) arm-direction angle, (n,) [PE, SE] distance) between (n, 3) actual and reference alpha, deg."""
    a, r = np.asarray(actual_deg, dtype=float)[:, 1:], np.asarray(reference_deg, dtype=float)[:, 1:]
    cos = np.clip(np.sum(arm_direction(a) * arm_direction(r), axis=1), -1.0, 1.0)
    return np.degrees(np.arccos(cos)), np.linalg.norm(r - a, axis=1)


def guidance_figures(
    t_s: np.ndarray,
    unsafe: np.ndarray,
    actual_deg: np.ndarray,
    reference_raw_deg: np.ndarray,
    tau_nm: np.ndarray,
    outside_rom: np.ndarray | None = None,
) -> GuidanceFigures:
    """The figures for (n,) tick times s, (n,) unsafe flags, (n, 3) actual and raw reference alpha deg, (n, 3)
    shoulder torques Nm, and (n,) outside-the-range-of-motion flags if known (all of the same ticks)."""
    t = np.asarray(t_s, dtype=float)
    u = np.asarray(unsafe, dtype=bool)
    n = len(t)
    if n == 0:
        return GuidanceFigures(0, 0, 0.0, (), None, None, 0.0, 0.0, 0.0, 0.0)
    dt = np.diff(t, append=t[-1] + (float(np.median(np.diff(t))) if n > 1 else 0.0))
    edges = np.diff(u.astype(np.int8), prepend=np.int8(0))
    entries = np.flatnonzero(edges == 1)
    exits = np.flatnonzero(edges == -1)
    episodes = tuple(float(t[x] - t[e]) for e, x in zip(entries, exits, strict=False))
    if u.any():
        deep, deep_map = depth_deg(np.asarray(actual_deg)[u], np.asarray(reference_raw_deg)[u])
        deepest, deepest_map = float(deep.max()), float(deep_map.max())
    else:
        deepest = deepest_map = 0.0
    tau = np.asarray(tau_nm, dtype=float).reshape(n, -1)
    norm = np.linalg.norm(tau, axis=1)
    step = np.linalg.norm(np.diff(tau, axis=0), axis=1) if n > 1 else np.zeros(1)
    return GuidanceFigures(
        entries=len(entries),
        exits=len(exits),
        time_guided_s=float(np.sum(dt[u])),
        episodes_s=episodes,
        first_entry_s=float(t[entries[0]]) if len(entries) else None,
        first_exit_s=float(t[exits[0]]) if len(exits) else None,
        deepest_deg=deepest,
        deepest_map_deg=deepest_map,
        peak_torque_nm=float(norm.max()),
        max_torque_step_nm=float(step.max()),
        **_split(dt, u, outside_rom),
    )


def _split(dt: np.ndarray, unsafe: np.ndarray, outside_rom: np.ndarray | None) -> dict[str, float | None]:
    if outside_rom is None:
        return {"time_in_zones_s": None, "time_at_range_limits_s": None}
    out = np.asarray(outside_rom, dtype=bool)
    return {"time_in_zones_s": float(np.sum(dt[unsafe & ~out])), "time_at_range_limits_s": float(np.sum(dt[out]))}


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def _split_text(g: dict[str, Any]) -> str:
    if g.get("time_in_zones_s") is None:
        return ""
    return f" ({g['time_in_zones_s']:.2f} s by strain zones, {g['time_at_range_limits_s']:.2f} s at range limits)"


def describe(figures: dict[str, object]) -> str:
    """One line for people, from GuidanceFigures.as_dict() (a summary's "guidance")."""
    g: dict[str, Any] = dict(figures)
    if not g["entries"]:
        return "guidance: no zone entered"
    first = f"first entry at {g['first_entry_s']:.2f} s" + (
        f", out again at {g['first_exit_s']:.2f} s" if g["first_exit_s"] is not None else ", not out by the end"
    )
    longest = f"; longest return to safe {g['max_return_s']:.2f} s" if g["max_return_s"] is not None else ""
    return (
        f"guidance: {_count(g['entries'], 'zone entry', 'zone entries')}, "
        f"{_count(g['exits'], 'guided exit', 'guided exits')} ({first}); "
        f"guided {g['time_guided_s']:.2f} s{_split_text(g)}; "
        f"deepest {g['deepest_deg']:.2f} deg past the safe reference ({g['deepest_map_deg']:.2f} deg on the map); "
        f"guiding torque up to {g['peak_torque_nm']:.2f} Nm, at most {g['max_torque_step_nm']:.3f} Nm per tick{longest}"
    )
