"""The `explore` scenario over many seeds: does the redundant arm stay clear of the safe state? (issue 11, 4)

    .venv/bin/python scripts/explore_seeds.py [--seeds 0-9] [--duration 120] [--threshold 2.4] [--jobs 1]
                                              [--no-null-space] [--shoulder X,Y,Z] [--yaw DEG] [--json FILE]

Each seed runs one simulated session (MuJoCo stand-in, demo patient and maps, free mode, 500 Hz, not real time)
and prints one markdown row (docs/control.md): how it ended (the safe state and its reason, or the duration),
the peak joint speed as a ratio to the joint's rated speed (and which joint; the safe state is entered above 2),
the closest any joint came to its position limit (deg, and which joint; negative: past it, into MuJoCo's soft
limit), the closest a wrist joint (A5-A7) came, the joints that came within 1 deg of a limit, the smallest
manipulability sqrt(det(J J^T)) of the arm frame's Jacobian, and the time guided (unsafe, so guided by the law).
A session is two processes (the loop and its log writer), so the default of one job keeps to the machine's two
cores.
--no-null-space runs the law without its null-space torque, as it was before issue 11. --shoulder and --yaw place
the patient elsewhere than the demo profile does (its p_base_shoulder_m, m, and R_base_shoulder = Rz(yaw)): the
placements of scripts/placement_study.py.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def run_seed(
    seed: int,
    duration_s: float,
    threshold: float,
    null_space: bool,
    folder: str,
    placement: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One explore session; its figures (see the module docstring). placement: profile fields replacing the demo
    profile's (R_base_shoulder, p_base_shoulder_m)."""
    import numpy as np

    from controller.control.config import PatientPlacement, SessionConfig
    from controller.control.log_reader import read_log, summarize
    from controller.control.session import run_session
    from controller.robot.description import DQ_MAX, Q_LOWER, Q_UPPER
    from controller.robot.model import RobotModel

    profile = {**json.loads((REPO / "profiles" / "demo" / "patient.json").read_text()), **(placement or {})}
    log_path = Path(folder) / f"explore-{seed}.mcap"
    config = SessionConfig.model_validate(
        {
            "patient": PatientPlacement.from_profile(profile, name="demo"),
            "maps_path": REPO / "profiles" / "demo" / "strainmaps.npz",
            "threshold": threshold,
            "scenario": "explore",
            "seed": seed,
            "duration_s": duration_s,
            "realtime": False,
            "log_path": log_path,
            "null_space": {"enabled": null_space},
        }
    )
    t0 = time.perf_counter()
    outcome = run_session(config)
    wall_s = time.perf_counter() - t0
    log = read_log(log_path)
    summary = summarize(log)
    q, dq = log.field("/joint_state", "q"), log.field("/joint_state", "dq")
    ratio = np.abs(dq) / DQ_MAX  # (n, 7)
    distance = np.minimum(q - Q_LOWER, Q_UPPER - q)  # (n, 7) rad
    robot = RobotModel()
    every = max(1, len(q) // 6000)  # the manipulability on every 10th tick or so (0.02 s at 500 Hz)
    w = [math.sqrt(max(float(np.linalg.det(J @ J.T)), 0.0)) for J in (robot.arm_jacobian(x) for x in q[::every])]
    log_path.unlink()
    k_speed, k_limit = (
        np.unravel_index(ratio.argmax(), ratio.shape),
        np.unravel_index(distance.argmin(), distance.shape),
    )
    return {
        "seed": seed,
        "null_space": null_space,
        "safe_state": outcome.safe_state,
        "reason": outcome.reason,
        "duration_s": outcome.duration_s,
        "peak_speed_ratio": float(ratio[k_speed]),
        "peak_speed_joint": f"A{k_speed[1] + 1}",
        "closest_limit_deg": math.degrees(float(distance[k_limit])),
        "closest_limit_joint": f"A{k_limit[1] + 1}",
        "closest_limit_per_joint_deg": np.degrees(distance.min(axis=0)).round(2).tolist(),
        "closest_wrist_deg": math.degrees(float(distance[:, 4:].min())),
        "p_base_shoulder_m": list(profile["p_base_shoulder_m"]),
        "min_manipulability": float(min(w)),
        "guided_s": summary["guidance"]["time_guided_s"],
        "wall_s": wall_s,
    }


def row(r: dict[str, Any]) -> str:
    per_joint = r["closest_limit_per_joint_deg"]
    at_limit = ", ".join(f"A{j + 1}" for j, d in enumerate(per_joint) if d < 1.0)
    end = f"safe state at {r['duration_s']:.1f} s: {r['reason']}" if r["safe_state"] else "no (duration)"
    return (
        f"| {r['seed']} | {end} | {r['peak_speed_ratio']:.2f} ({r['peak_speed_joint']}) "
        f"| {r['closest_limit_deg']:.1f} ({r['closest_limit_joint']}) | {r['closest_wrist_deg']:.1f} "
        f"| {at_limit or '-'} "
        f"| {r['min_manipulability']:.4f} "
        f"| {r['guided_s']:.1f} |"
    )


def seeds(text: str) -> list[int]:
    """'0-9' or '0,3,5' -> the seeds."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def vector3(text: str) -> list[float]:
    """'x,y,z' -> three finite numbers."""
    values = [float(v) for v in text.split(",")]
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"want three finite numbers x,y,z, got {text!r}")
    return values


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=seeds, default=list(range(10)), help="e.g. 0-9 or 1,4 (default 0-9)")
    parser.add_argument("--duration", type=float, default=120.0, help="seconds of session per seed (default 120)")
    parser.add_argument("--threshold", type=float, default=2.4, help="percent strain (default 2.4)")
    parser.add_argument("--jobs", type=int, choices=(1, 2), default=1, help="sessions at once (default 1)")
    parser.add_argument("--no-null-space", action="store_true", help="the law without its null-space torque")
    parser.add_argument("--shoulder", type=vector3, help="p_base_shoulder_m X,Y,Z in m (default the demo profile's)")
    parser.add_argument("--yaw", type=float, help="R_base_shoulder = Rz(yaw), deg (default the demo profile's)")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()
    placement: dict[str, Any] = {}
    if args.shoulder is not None:
        placement["p_base_shoulder_m"] = args.shoulder
    if args.yaw is not None:
        c, s = math.cos(math.radians(args.yaw)), math.sin(math.radians(args.yaw))
        placement["R_base_shoulder"] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    if placement:
        print(f"placement: {placement}")
    print("| seed | safe state | peak joint speed / rated | closest to a limit, deg | closest wrist (A5-A7), deg "
          "| within 1 deg of a limit | min manipulability | guided s |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    results: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [
            pool.submit(run_seed, s, args.duration, args.threshold, not args.no_null_space, tmp, placement)
            for s in args.seeds
        ]
        for future in futures:
            results.append(future.result())
            print(row(results[-1]), flush=True)
    clean = sum(not r["safe_state"] for r in results)
    print(f"\n{clean} of {len(results)} seeds without the safe state; "
          f"peak speed ratio {max(r['peak_speed_ratio'] for r in results):.2f}, "
          f"closest to a limit {min(r['closest_limit_deg'] for r in results):.1f} deg")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0 if clean == len(results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
