"""From one tick's results to the session log's messages (plain dicts of the fields in controller.control.messages).

The control loop only packs a tick into a flat list of numbers (`pack_tick`, a few microseconds); the log writer
process turns it into the channels' messages (`TickMessageBuilder`), deriving there what is only for display and
analysis: the strain at the pose, the shoulder torques, the quaternions.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from controller.control.guidance_reason import guidance_reason, tendon_thresholds
from controller.control.law import SafetyController, TickResult
from controller.control.strain_probe import StrainProbe
from controller.shoulder import ShoulderFrame


def pack_tick(result: TickResult, q: np.ndarray, dq: np.ndarray, tau_measured: np.ndarray, zones_version: int) -> list:
    """One tick as plain Python lists (what the log writer needs and nothing derived)."""
    s = result.safety
    w = result.wrench
    maps = [[m.index, m.ar, m.weight, float(m.point[0]), float(m.point[1]), bool(m.unsafe)] for m in s.maps]
    return [
        q.tolist(), dq.tolist(), result.tau_cmd.tolist(), tau_measured.tolist(),
        result.alpha.tolist(), result.alpha_ref.tolist(), result.alpha_ref_raw.tolist(),
        result.R_act.ravel().tolist(), result.p_act.tolist(), result.R_ref.ravel().tolist(), result.p_ref.tolist(),
        w.F_base.tolist(), w.M_base.tolist(), result.F_g.tolist(), result.M_g.tolist(),
        bool(result.saturated), bool(s.unsafe), bool(s.outside_rom), maps, zones_version,
    ]  # fmt: skip


def _quat_xyzw(R_flat: list[float]) -> list[float]:
    # scalar-last, as Foxglove expects; Pinocchio's Eigen conversion costs ~1 us, SciPy's ~10 us
    return pin.Quaternion(np.array(R_flat).reshape(3, 3)).coeffs().tolist()


class TickMessageBuilder:
    """Builds a tick's messages from pack_tick's list (runs in the log writer process; picklable)."""

    def __init__(self, probe: StrainProbe, shoulder: ShoulderFrame) -> None:
        self.probe = probe
        self.shoulder = shoulder

    def __call__(self, packed: list) -> dict[str, dict[str, Any]]:
        (q, dq, tau_cmd, tau_measured, alpha, alpha_ref, alpha_raw, R_act, p_act, R_ref, p_ref,
         F, M, F_g, M_g, saturated, unsafe, outside_rom, maps, zones_version) = packed  # fmt: skip
        strain = self.probe.at(alpha)
        tau_shoulder = self.shoulder.shoulder_torques(alpha, F, M)
        return {
            "/joint_state": {"q": q, "dq": dq, "tau_cmd": tau_cmd, "tau_measured": tau_measured},
            "/arm/actual": {"frame_id": "base", "position": p_act, "orientation": _quat_xyzw(R_act)},
            "/arm/reference": {"frame_id": "base", "position": p_ref, "orientation": _quat_xyzw(R_ref)},
            "/shoulder/angles": {"actual": alpha, "reference": alpha_ref, "reference_raw": alpha_raw},
            "/strain": {"tendons": strain.tolist(), "combined": float(np.max(strain))},
            "/safety": {
                "unsafe": unsafe,
                "outside_rom": outside_rom,
                "maps": [
                    {"index": i, "ar": ar, "weight": w, "point": [pe, se], "unsafe": u} for i, ar, w, pe, se, u in maps
                ],
                "zones_version": zones_version,
            },
            "/wrench": {
                "force": F,
                "torque": M,
                "gravity_force": F_g,
                "gravity_torque": M_g,
                "saturated": saturated,
                "high_stiffness": unsafe,
            },
            "/shoulder/torques": {"tau": tau_shoulder.tolist()},
        }


def telemetry_message(
    controller: SafetyController, t_s: float, state: str, result: TickResult, zones_version: int, q: Any = None
) -> dict[str, Any]:
    """The decimated live message (UDP, then the server's WebSocket); q: the joint angles (rad), for 3D views."""
    strain = controller.strain(result)
    field = controller.field
    return {
        "t": t_s,
        "q": [] if q is None else [float(v) for v in q],
        "wall_ns": time.time_ns(),  # when it left the control process (UTC ns): for latency measurements
        "state": state,
        "alpha": result.alpha.tolist(),
        "alpha_ref": result.alpha_ref.tolist(),
        "unsafe": bool(result.safety.unsafe),
        "map_index": result.safety.maps[0].index
        if result.safety.maps[0].weight >= result.safety.maps[1].weight
        else result.safety.maps[1].index,
        "strain": float(np.max(strain)),
        # per tendon, in the maps' order (the session view's tendons): the strain at the pose and the threshold
        # the control process applies (None: the tendon does not count), for the clinician's live traces
        "strain_tendons": strain.tolist(),
        "threshold_tendons": tendon_thresholds(field.zones.threshold, controller.probe.tendons),
        # why the arm is guided (None when safe): a zone and its tendon, or the range-of-motion limits passed
        "reason": guidance_reason(
            result.safety, result.alpha.tolist(), field.rom, strain, controller.probe.tendons, field.zones.threshold
        ),
        "tau_shoulder": controller.shoulder_torques(result).tolist(),  # the guidance torque [AR, PE, SE], Nm
        "force": result.wrench.F_base.tolist(),
        "zones_version": zones_version,
    }
