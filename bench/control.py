"""The control step: its cost split (safety reference, kinematics, dynamics, impedance, logging) and the whole
step, on the states of a simulated exp3 session; then the deadline-miss rate of real-time sessions at 500 Hz
and 1 kHz (60 s each; 10 s with --quick)."""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.__main__ import REPO, load_maps, per_call_us
from controller.backends.mujoco_backend import MujocoBackend
from controller.control.backend_options import MujocoOptions
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.log_reader import read_log
from controller.control.null_space import NullSpaceConfig, NullSpaceController
from controller.control.records import TickMessageBuilder, pack_tick
from controller.control.session import build_controller, run_session
from controller.control.session_log import SessionLog
from controller.robot.model import RobotModel

PROFILE = json.loads((REPO / "profiles" / "demo" / "patient.json").read_text())


def _config(maps_path: Path, log_path: Path, rate_hz: float, duration_s: float, realtime: bool) -> SessionConfig:
    return SessionConfig(
        patient=PatientPlacement.from_profile(PROFILE, name="bench"),
        maps_path=maps_path,
        backend=MujocoOptions(scenario="exp3"),
        rate_hz=rate_hz,
        duration_s=duration_s,
        realtime=realtime,
        log_path=log_path,
        max_consecutive_misses=1000,  # measure the misses, do not stop on them
        max_miss_fraction=1.0,
        hold_s=0.0,
    )


def bench_control(runs: int, quick: bool = False) -> None:
    maps, label = load_maps()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        maps_path = folder / "maps.npz"
        maps.save(maps_path)
        cfg = _config(maps_path, folder / "states.mcap", 500.0, 20.0, realtime=False)
        # the states of a real session, to replay through each stage
        backend = MujocoBackend.from_profile(PROFILE, "exp3", 500.0)
        robot = RobotModel()
        states = []
        controller = build_controller(cfg, maps, robot)
        for _ in range(10_000):
            st = backend.read_state()
            states.append((st.q.copy(), st.dq.copy()))
            backend.send_command(controller.tick(st.q, st.dq).tau_cmd)
            backend.step()
        idx = np.arange(len(states), dtype=float)[:, None]
        controller = build_controller(cfg, maps, robot)
        results = [controller.tick(q, dq) for q, dq in states]
        shoulder, field, impedance = controller.shoulder, controller.field, controller.impedance
        log = SessionLog(folder / "bench.mcap", {"bench": "1"}, builder=TickMessageBuilder(controller.probe, shoulder))
        zero = np.zeros(6)
        null_space = NullSpaceController(robot, NullSpaceConfig(enabled=True, start_ramp_s=0.0), cfg.dt)
        jacobians = [robot.arm_jacobian(q) for q, _ in states]

        def kinematics(k: np.ndarray) -> None:
            q, _ = states[int(k[0])]
            R, _ = robot.arm_pose(q)
            robot.arm_jacobian(q)
            alpha = shoulder.angles(R)
            shoulder.ee_pose(alpha)

        def dynamics(k: np.ndarray) -> None:
            q, dq = states[int(k[0])]
            robot.gravity(q)
            robot.nonlinear(q, dq)

        def impedance_stage(k: np.ndarray) -> None:
            r = results[int(k[0])]
            w = impedance.wrench(r.R_ref, r.p_ref, zero, r.R_act, r.p_act, zero, high=True)
            shoulder.shoulder_torques(r.alpha, w.F_base, w.M_base)

        builder = TickMessageBuilder(controller.probe, shoulder)

        def building(k: np.ndarray) -> None:
            i = int(k[0])
            q, dq = states[i]
            builder(pack_tick(results[i], q, dq, q, 1))

        def logging(k: np.ndarray) -> None:
            i = int(k[0])
            q, dq = states[i]
            log.write_tick(i * 0.002, pack_tick(results[i], q, dq, q, 1))
            log.kick()

        controller.reset()

        def whole(k: np.ndarray) -> None:
            i = int(k[0])
            q, dq = states[i]
            r = controller.tick(q, dq)
            log.write_tick(i * 0.002, pack_tick(r, q, dq, q, 1))
            log.kick()

        stages = {
            "safety reference": lambda k: field.reference(results[int(k[0])].alpha),
            "kinematics (robot + shoulder)": kinematics,
            "dynamics (Pinocchio g, C dq + g)": dynamics,
            "impedance + shoulder torques": impedance_stage,
            "log: pack + send to the writer": logging,
            "log: build messages (writer process)": building,
            "whole step (tick + logging)": whole,
            "null-space law (in the tick)": lambda k: null_space(*states[int(k[0])], jacobians[int(k[0])]),
        }
        print(f"\n== control step on {len(states)} states of an exp3 session on {label}, {runs} runs")
        print("   (targets: whole step <= 100 us median, <= 250 us p99)")
        for name, fn in stages.items():
            med, p99 = [], []
            for _ in range(runs):
                field.reset()
                t = per_call_us(fn, idx)
                med.append(float(np.median(t)))
                p99.append(float(np.percentile(t, 99)))
            print(f"  {name:34s} median {statistics.median(med):6.1f} us, p99 {statistics.median(p99):6.1f} us")
        log.close()

        bench_realtime(maps_path, folder, 10.0 if quick else 60.0)


def _burner(stop: Any) -> None:
    while not stop.is_set():
        sum(i * i for i in range(10_000))  # a busy normal-priority process (a browser, a map job)


def bench_realtime(
    maps_path: Path, folder: Path, duration: float, rates: tuple[float, ...] = (500.0, 1000.0), load: bool = False
) -> None:
    """Real-time sessions at normal scheduling and at SCHED_FIFO 50, side by side (alternating), optionally with
    both cores kept busy by other processes; deadline misses are ticks late by more than half a period."""
    import multiprocessing as mp

    burners: list[Any] = []
    stop = mp.get_context("spawn").Event()
    if load:
        burners = [mp.get_context("spawn").Process(target=_burner, args=(stop,), daemon=True) for _ in range(2)]
        for b in burners:
            b.start()
    what = "with both cores busy (2 burner processes)" if load else "on the machine as it is"
    print(f"\n== real-time sessions, {duration:g} s each, {what} (target < 0.1 % misses at 500 Hz)")
    try:
        for rate in rates:
            misses: dict[int, float] = {}
            for priority in (0, 50):
                log_path = folder / f"rt-{rate:g}-{priority}.mcap"
                cfg = _config(maps_path, log_path, rate, duration, realtime=True)
                cfg = cfg.model_copy(update={"realtime_priority": priority})
                t0 = time.perf_counter()
                outcome = run_session(cfg)
                wall = time.perf_counter() - t0
                data = read_log(log_path)
                sched = next(m["reason"] for _, m in data.messages["/events"] if m["kind"] == "scheduling")
                tick_us = data.field("/timing", "tick_us")
                late_us = data.field("/timing", "late_us")
                misses[priority] = 100 * outcome.deadline_misses / max(outcome.ticks, 1)
                print(
                    f"  {rate:6g} Hz, {sched:28s}: {outcome.ticks} ticks in {wall:.1f} s, {outcome.deadline_misses} "
                    f"misses ({misses[priority]:.3f} %); tick median {np.median(tick_us):.0f} us, p99 "
                    f"{np.percentile(tick_us, 99):.0f} us; lateness p99 {np.percentile(late_us, 99):.0f} us, max "
                    f"{late_us.max():.0f} us"
                )
                log_path.unlink()
            if misses[50] > 0:
                print(f"  {rate:6g} Hz: misses normal / SCHED_FIFO = {misses[0] / misses[50]:.1f}x")
    finally:
        stop.set()
        for b in burners:
            b.join(timeout=5)


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m bench.control", description=__doc__)
    parser.add_argument("--realtime-only", action="store_true", help="only the real-time sessions")
    parser.add_argument("--seconds", type=float, default=60.0, help="length of each real-time session (s)")
    parser.add_argument("--load", action="store_true", help="keep both cores busy with other processes")
    parser.add_argument("--runs", type=int, default=5, help="repetitions of the step measurements")
    args = parser.parse_args()
    if not args.realtime_only:
        bench_control(args.runs)
        return
    maps, _label = load_maps()
    with tempfile.TemporaryDirectory() as tmp:
        maps_path = Path(tmp) / "maps.npz"
        maps.save(maps_path)
        bench_realtime(maps_path, Path(tmp), args.seconds, load=args.load)


if __name__ == "__main__":
    main()
