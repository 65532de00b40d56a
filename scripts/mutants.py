"""Safety mutants: apply each of a curated list of safety-relevant mutations to a copy of the repository, run
the tests that should catch it, and report caught / missed. Exit status 1 if any mutant is missed (or its
original snippet is no longer in the code, or the unmutated tests fail), 0 if every one is caught.

    .venv/bin/python scripts/mutants.py               # all
    .venv/bin/python scripts/mutants.py -k hold       # the mutants whose name contains "hold"
    .venv/bin/python scripts/mutants.py --list
    .venv/bin/python scripts/mutants.py --jobs 1      # one mutant at a time (default 2, one copy per job)

Each mutant: the file, the exact original snippet (it must occur exactly once), its replacement, the tests to
run (in order, fastest catcher first; pytest stops at the first failure), and why it matters. The copy is the
working tree as it is (tracked and untracked files that git does not ignore; `git ls-files -co
--exclude-standard`), made once in a temporary folder; each mutant is applied there, its tests run with this
repository's interpreter, and the file is restored. A mutant is caught when pytest reports failed tests (exit 1);
an error (collection, usage, timeout) is reported as such and counts as not caught.

Why not mutmut (or cosmic-ray): they generate every syntactic mutation of the chosen files and run the test
command for each; on the control and safety modules that is thousands of mutants, most of them not about
safety (a docstring, a log message), each needing a closed-loop simulation of several seconds: days on this
machine. A curated list names the behaviour each mutation breaks and the test meant to catch it, and runs in
minutes. The list grows with each safety feature (the FRI faults when they exist).
"""

from __future__ import annotations

import argparse
import queue
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

REPO = Path(__file__).resolve().parents[1]
TIMEOUT_S = 600  # per mutant


class Mutant(NamedTuple):
    name: str
    path: str  # relative to the repository
    original: str  # must occur exactly once in the file
    replacement: str
    tests: tuple[str, ...]  # pytest node ids, relative to the repository
    why: str
    more: tuple[
        tuple[str, str], ...
    ] = ()  # further (original, replacement) edits of the same file, if one is not enough


SB = "tests/test_safety_behaviour.py::"

MUTANTS: tuple[Mutant, ...] = (
    Mutant(
        "hold-zero-torque",
        "controller/control/safe_state.py",
        "        return self.c.guard(tau).tau",
        "        return np.zeros(7)",
        (
            SB + "test_the_safe_state_carries_the_arms_weight_and_does_not_let_it_sag",
            SB + "test_the_safe_state_holds_the_pose_against_the_patient",
        ),
        "the safe state and pause must hold the arm, not let it fall or follow the patient's pull",
    ),
    Mutant(
        "hold-low-stiffness",
        "controller/control/safe_state.py",
        "np.zeros(6), R_act, p_act, J @ dq, high=True)",
        "np.zeros(6), R_act, p_act, J @ dq, high=False)",
        (SB + "test_the_safe_state_holds_the_pose_against_the_patient",),
        "the hold uses the high stiffness: half of it lets the patient pull the arm twice as far",
    ),
    Mutant(
        "hold-without-arm-gravity",
        "controller/control/safe_state.py",
        "            F_g, M_g = self.c.arm_gravity(R_act, p_act)",
        "            pass",
        (SB + "test_the_safe_state_carries_the_arms_weight_and_does_not_let_it_sag",),
        "the hold carries the arm's weight; without it the arm sags in the safe state",
    ),
    Mutant(
        "pause-never-holds",
        "controller/control/loop.py",
        "                if name == Command.PAUSE and state == LoopState.RUNNING:\n"
        "                    state = LoopState.PAUSED",
        "                if name == Command.PAUSE and state == LoopState.RUNNING:\n                    pass",
        (SB + "test_pause_holds_the_pose_and_resume_gives_the_motion_back",),
        "pause must hold the pose (the therapist's pause is a safety action)",
    ),
    Mutant(
        "never-high-stiffness-in-a-zone",
        "controller/control/law.py",
        "        target = 1.0 if safety.unsafe else 0.0",
        "        target = 0.0",
        (
            SB + "test_at_rest_in_a_zone_the_law_commands_exactly_k_high_times_the_error",
            SB + "test_inside_a_zone_the_stiffness_is_high_and_the_wrench_is_the_configured_k_times_the_error",
        ),
        "inside a zone the robot must switch to the high stiffness (thesis II.C)",
    ),
    Mutant(
        "no-stiffness-ramp",
        "controller/control/law.py",
        "        self.blend_step = self.dt / stiffness_ramp_s if stiffness_ramp_s > 0 else 1.0",
        "        self.blend_step = 1e-4",
        (SB + "test_inside_a_zone_the_stiffness_is_high_and_the_wrench_is_the_configured_k_times_the_error",),
        "the ramp to the high stiffness takes 0.1 s, not seconds (a slow ramp leaves the zone guarded softly)",
    ),
    Mutant(
        "joint-speed-check-removed",
        "controller/control/loop.py",
        "            if (np.abs(dq) > dq_bound).any():",
        "            if False:",
        (SB + "test_a_joint_speed_just_above_twice_the_rated_one_stops_at_once",),
        "a measured joint speed above twice the rated one is a bad measurement: stop at once, no hold on it",
    ),
    Mutant(
        "joint-speed-bound-loosened",
        "controller/control/loop.py",
        "dq_bound = 2.0 * np.asarray(DQ_MAX, dtype=float)  # rad/s: twice the rated speed (the datasheet's)",
        "dq_bound = 2.5 * np.asarray(DQ_MAX, dtype=float)  # rad/s: twice the rated speed (the datasheet's)",
        (SB + "test_a_joint_speed_just_above_twice_the_rated_one_stops_at_once",),
        "the bound is twice the rated speed (docs/control.md), not more",
    ),
    Mutant(
        "joint-speed-bound-tightened",
        "controller/control/loop.py",
        "dq_bound = 2.0 * np.asarray(DQ_MAX, dtype=float)  # rad/s: twice the rated speed (the datasheet's)",
        "dq_bound = 1.5 * np.asarray(DQ_MAX, dtype=float)  # rad/s: twice the rated speed (the datasheet's)",
        (SB + "test_a_joint_speed_just_below_twice_the_rated_one_is_not_a_fault",),
        "a bound below the documented one stops sessions for no fault",
    ),
    Mutant(
        "session-stiffness-ignored",
        "controller/control/session.py",
        "        high=StiffnessProfile(config.k_high_pos, config.k_high_rot),",
        "        high=StiffnessProfile(800.0, 30.0),",
        (
            SB + "test_every_session_parameter_reaches_the_control_law",
            SB + "test_inside_a_zone_the_stiffness_is_high_and_the_wrench_is_the_configured_k_times_the_error",
        ),
        "the clinician's stiffness must reach the control law, not only the stored session record",
    ),
    Mutant(
        "session-low-stiffness-ignored",
        "controller/control/session.py",
        "        low=StiffnessProfile(config.k_low_pos, config.k_low_rot),",
        "        low=StiffnessProfile(400.0, 15.0),",
        (SB + "test_every_session_parameter_reaches_the_control_law",),
        "the clinician's low stiffness must reach the control law",
    ),
    Mutant(
        "session-wrench-limits-ignored",
        "controller/control/session.py",
        "        limits=WrenchLimits(config.force_max_n, config.moment_max_nm),",
        "        limits=WrenchLimits(),",
        (SB + "test_every_session_parameter_reaches_the_control_law",),
        "the session's wrench caps must bound the command",
    ),
    Mutant(
        "session-torque-rate-ignored",
        "controller/control/session.py",
        "config.torque_limit_fraction * tau_rated, config.dtau_max_nm_s, config.dt)",
        "config.torque_limit_fraction * tau_rated, 500.0, config.dt)",
        (SB + "test_every_session_parameter_reaches_the_control_law",),
        "the session's torque-rate limit must reach the guard",
    ),
    Mutant(
        "session-offset-rate-ignored",
        "controller/control/session.py",
        "        offset_rate_deg_s=config.offset_rate_deg_s,",
        "        offset_rate_deg_s=60.0,",
        (SB + "test_every_session_parameter_reaches_the_control_law",),
        "the session's guiding-offset rate limit must reach the law",
    ),
    Mutant(
        "zone-boundary-unsafe-map-safe-set",
        "controller/safety/map_safe_set.py",
        "        return [k for k, z in enumerate(self.ellipses) if z.value(pe, se) < 1.0]",
        "        return [k for k, z in enumerate(self.ellipses) if z.value(pe, se) <= 1.0]",
        (SB + "test_a_point_exactly_on_an_ellipse_is_safe_and_just_inside_is_not",),
        "inside a zone is strictly < 1 (thesis eq. A.1); the boundary, where safe references land, is safe",
    ),
    Mutant(
        "zone-boundary-unsafe-ellipse",
        "controller/zones/ellipse.py",
        "        return self.value(p) < 1.0",
        "        return self.value(p) <= 1.0",
        (SB + "test_a_point_exactly_on_an_ellipse_is_safe_and_just_inside_is_not",),
        "Ellipse.contains is strict too",
    ),
    Mutant(
        "guard-rate-limit-removed",
        "controller/control/guard.py",
        "        limited = np.minimum(np.maximum(clipped, self._previous - self.step_max), "
        "self._previous + self.step_max)",
        "        limited = clipped",
        ("tests/test_control_guard.py", SB + "test_the_safe_state_holds_the_pose_against_the_patient"),
        "the command never jumps: at most dtau_max per second per joint",
    ),
    Mutant(
        "guard-saturation-removed",
        "controller/control/guard.py",
        "        clipped = np.minimum(np.maximum(tau, -self.tau_limit), self.tau_limit)",
        "        clipped = tau",
        ("tests/test_control_guard.py",),
        "the command is saturated at the configured fraction of the rated torques",
    ),
    Mutant(
        "guard-rated-check-removed",
        "controller/control/guard.py",
        "        if (np.abs(limited) > self.tau_rated).any():",
        "        if False:",
        ("tests/test_control_guard.py::test_rated_torque_check_fires",),
        "the last line no configuration or code error gets past: a check that exists must fire",
    ),
    Mutant(
        "guard-non-finite-passes",
        "controller/control/guard.py",
        "        if tau.shape != self.tau_rated.shape or not np.all(np.isfinite(tau)):",
        "        if tau.shape != self.tau_rated.shape:",
        ("tests/test_control_guard.py",),
        "a non-finite command must never reach the robot",
    ),
    Mutant(
        "deadline-lateness-threshold",
        "controller/control/safe_state.py",
        "        missed = late_s > 0.5 * self.dt",
        "        missed = late_s > 5.0 * self.dt",
        ("tests/test_control_units.py::test_deadline_monitor_budget",),
        "a tick is late at half a period; counting only gross lateness hides a stalling loop",
    ),
    Mutant(
        "deadline-consecutive-ignored",
        "controller/control/safe_state.py",
        "        if self.consecutive > self.max_consecutive:",
        "        if False:",
        ("tests/test_control_units.py::test_deadline_monitor_budget",),
        "a stall (20 late ticks in a row) must enter the safe state",
    ),
    Mutant(
        "deadline-fraction-loosened",
        "controller/control/safe_state.py",
        "sum(self.window) > self.max_fraction * len(self.window)",
        "sum(self.window) > 10 * self.max_fraction * len(self.window)",
        ("tests/test_control_units.py::test_deadline_monitor_budget",),
        "more than max_miss_fraction of the last second late must enter the safe state",
    ),
    Mutant(
        "deadline-never-enters-safe-state",
        "controller/control/loop.py",
        "                if why is not None and state == LoopState.RUNNING:",
        "                if False:",
        ("tests/test_control_session.py::test_deadline_misses_enter_the_safe_state",),
        "the monitor's verdict must reach the loop",
    ),
    Mutant(
        "ar-interpolation-first-map-only",
        "controller/safety/field.py",
        "        p_pe = pe + (1.0 - w) * (r0.point[0] - pe) + w * (r1.point[0] - pe)",
        "        p_pe = pe + (r0.point[0] - pe)",
        ("tests/test_safety.py::test_reference_is_the_closest_boundary_point_and_interpolates_in_ar",),
        "the reference is interpolated linearly in AR between the adjacent maps (thesis Fig. 6)",
    ),
    Mutant(
        "ar-interpolation-weight",
        "controller/safety/field.py",
        "        return j, j + 1, (ar - self._ar[j]) / (self._ar[j + 1] - self._ar[j])",
        "        return j, j + 1, 0.5",
        ("tests/test_safety.py::test_reference_is_the_closest_boundary_point_and_interpolates_in_ar",),
        "the weight of each adjacent map is its distance in AR",
    ),
    Mutant(
        "unsafe-only-on-the-first-map",
        "controller/safety/field.py",
        "        unsafe = outside or (r0.unsafe and r0.weight > 0.0) or (r1.unsafe and r1.weight > 0.0)",
        "        unsafe = outside or (r0.unsafe and r0.weight > 0.0)",
        (SB + "test_unsafe_on_either_adjacent_map_is_unsafe",),
        "unsafe on either adjacent map means high stiffness (thesis II.C)",
    ),
    Mutant(
        "hysteresis-off",
        "controller/safety/field.py",
        "        memory = self._memory.get(i) if self.hysteresis else None",
        "        memory = None",
        (
            "tests/test_safety.py::test_keeps_the_side_the_zone_was_entered_from",
            "tests/test_safety.py::test_side_switches_once_past_the_band_and_does_not_chatter",
        ),
        "the reference keeps the side the patient entered from; without it, it jumps across the medial axis",
    ),
    Mutant(
        "law-without-arm-gravity",
        "controller/control/law.py",
        "        F = np.concatenate((wrench.F_base + F_g, wrench.M_base + M_g))",
        "        F = np.concatenate((wrench.F_base, wrench.M_base))",
        (SB + "test_while_safe_the_command_is_exactly_the_arms_weight",),
        "the robot carries the arm's weight (F_g, de Leva) while the patient moves freely",
    ),
    Mutant(
        "null-space-unprojected",
        "controller/control/null_space.py",
        "        tau = _project(tau0, J, JMinv, Lam)",
        "        tau = tau0.copy()",
        ("tests/test_control_null_space.py::test_the_null_space_torque_does_no_work_in_task_space",),
        "the posture, limit and alignment torques act in the null space only: unprojected, the patient feels them",
    ),
    Mutant(
        "friction-term-dropped",
        "controller/control/null_space.py",
        "            tau_friction = _friction_reaction(dq, J, JMinv, Lam, c)[0]",
        "            tau_friction = np.zeros(N_JOINTS)",
        (
            "tests/test_control_null_space.py::test_the_friction_term_cancels_the_task_acceleration_of_the_self_motions_friction",
            "tests/test_control_null_space.py::test_with_the_friction_term_the_self_motion_leaves_the_passive_arm_where_it_is",
        ),
        "the joints' friction against the elbow's self-motion would push the patient's arm (12 mm in 1 s measured)",
    ),
    Mutant(
        "friction-term-sign",
        "controller/control/null_space.py",
        "    return J.T @ (Lam @ (JMinv @ tau_f)), dq_n",
        "    return -(J.T @ (Lam @ (JMinv @ tau_f))), dq_n",
        (
            "tests/test_control_null_space.py::test_the_friction_term_cancels_the_task_acceleration_of_the_self_motions_friction",
            "tests/test_control_null_space.py::test_with_the_friction_term_the_self_motion_leaves_the_passive_arm_where_it_is",
        ),
        "the friction term cancels the friction's push on the arm; with its sign reversed it doubles it",
    ),
    Mutant(
        "joint-stops-dropped",
        "controller/control/law.py",
        "        command = self.guard(J.T @ F + tau_null + tau_friction + tau_stops)",
        "        command = self.guard(J.T @ F + tau_null + tau_friction)",
        (
            "tests/test_control_joint_stops.py::test_in_closed_loop_exp1_keeps_every_joint_off_its_limits_with_the_stops",
        ),
        "without the soft end stops the patient drives a wrist joint onto its limit, where a real iiwa stops",
    ),
    Mutant(
        "joint-stops-toward-the-limit",
        "controller/control/joint_stops.py",
        "        sign = np.where(to_lower <= to_upper, 1.0, -1.0)  # the push away from the nearer limit",
        "        sign = np.where(to_lower <= to_upper, -1.0, 1.0)  # the push away from the nearer limit",
        (
            "tests/test_control_joint_stops.py::test_near_a_limit_at_rest_the_stop_pushes_the_joint_away_and_no_other",
            "tests/test_control_joint_stops.py::test_in_closed_loop_exp1_keeps_every_joint_off_its_limits_with_the_stops",
        ),
        "an end stop that pushes toward the limit drives the joint onto it",
    ),
    Mutant(
        "joint-stops-undamped",
        "controller/control/joint_stops.py",
        "        tau = self._gain * depth * (sign * self._spring - self._damping * dq)",
        "        tau = self._gain * depth * (sign * self._spring)",
        (
            "tests/test_control_joint_stops.py::test_in_the_band_the_damper_resists_motion_both_ways",
            "tests/test_control_joint_stops.py::test_in_closed_loop_exp1_keeps_every_joint_off_its_limits_with_the_stops",
        ),
        "an undamped stop at the wrist (A6 near 0) spun A5 and A7 to twice their rated speed in 22 ms",
    ),
    Mutant(
        "joint-stops-no-start-ramp",
        "controller/control/joint_stops.py",
        "        self._gain = 0.0\n\n    def __call__",
        "        self._gain = 1.0\n\n    def __call__",
        ("tests/test_control_joint_stops.py::test_after_a_reset_the_stops_fade_in_over_the_start_ramp",),
        "a start inside a band would meet the full stop at once: a push on the arm at the first tick",
    ),
    Mutant(
        "hold-without-joint-stops",
        "controller/control/safe_state.py",
        "            tau = tau + self.c.joint_stops(q, dq)",
        "            tau = tau",
        ("tests/test_control_joint_stops.py::test_the_hold_keeps_the_end_stops",),
        "a pause can last minutes with the patient pushing: without the stops the hold lets a joint onto its limit",
    ),
    Mutant(
        "null-space-uncapped",
        "controller/control/null_space.py",
        "        scaled = peak > c.torque_max_nm",
        "        scaled = False",
        ("tests/test_control_null_space.py::test_the_null_space_torque_does_no_work_in_task_space",),
        "the null-space torque is capped (5 Nm per joint by default), and with it the speed it can cause",
    ),
    Mutant(
        "joint-limit-spring-reversed",
        "controller/control/null_space.py",
        "    return k * (np.maximum(margin - (q - lower), 0.0) - np.maximum(margin - (upper - q), 0.0))",
        "    return -k * (np.maximum(margin - (q - lower), 0.0) - np.maximum(margin - (upper - q), 0.0))",
        ("tests/test_control_null_space.py::test_near_a_limit_the_null_space_pushes_the_joint_away",),
        "near a position limit the null-space torque pushes the joint away from it, never toward it",
    ),
    Mutant(
        "alignment-spring-reversed",
        "controller/control/null_space.py",
        "            tau[i] = k * (margin - abs(x)) * min(max(x / _ALIGN_RAMP_RAD, -1.0), 1.0)",
        "            tau[i] = -k * (margin - abs(x)) * min(max(x / _ALIGN_RAMP_RAD, -1.0), 1.0)",
        ("tests/test_control_null_space.py::test_near_an_alignment_the_null_space_pushes_the_joint_away_from_zero",),
        "joints 2 and 6 are kept away from 0, where joints 1 and 3 (5 and 7) align and turn fast against each other",
    ),
    Mutant(
        "arm-gravity-forearm-forgotten",
        "controller/arm.py",
        "    F_base = np.array([0.0, 0.0, GRAVITY * (m_u + m_f)])",
        "    F_base = np.array([0.0, 0.0, GRAVITY * m_u])",
        (SB + "test_while_safe_the_command_is_exactly_the_arms_weight",),
        "the compensation carries the whole arm (upper arm, forearm and hand)",
    ),
    Mutant(
        "offset-rate-unlimited",
        "controller/control/law.py",
        "        v_wanted = np.minimum(np.maximum(error / self.offset_tau, -self.offset_rate), self.offset_rate)",
        "        v_wanted = error / self.offset_tau",
        (SB + "test_every_session_parameter_reaches_the_control_law",),
        "the guiding offset moves at most offset_rate_deg_s: a far safe pose is approached, not jumped to",
    ),
    Mutant(
        "wrench-force-unsaturated",
        "controller/impedance.py",
        "        if f_norm > f_max:",
        "        if False:",
        ("tests/test_impedance.py::test_force_saturation_keeps_direction_and_caps_the_norm",),
        "the guiding force is capped (60 N by default)",
    ),
    Mutant(
        "log-never-flushed",
        "controller/control/log_writer.py",
        "            self.flush()\n            self.last_flush = t_ns",
        "            self.last_flush = t_ns",
        (SB + "test_a_kill_loses_at_most_the_last_quarter_second_of_the_log[True]",),
        "a kill of the whole process group loses at most the last quarter second of the log: the writer flushes "
        "every 0.25 s of log time (and its chunks, 1 MiB uncompressed, close at each flush: both go here)",
        more=(("CHUNK_BYTES = 1024 * 1024", "CHUNK_BYTES = 64 * 1024 * 1024"),),
    ),
)


def copy_tree(dest: Path) -> None:
    """The working tree's tracked and untracked (not ignored) files, into dest."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPO, check=True,
                            capture_output=True).stdout.decode().split("\0")  # fmt: skip
    for rel in filter(None, listed):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def run_tests(tree: Path, tests: tuple[str, ...]) -> tuple[int, float, str]:
    """pytest on `tests` in `tree`, stopping at the first failure: (exit code, seconds, last output line)."""
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=", *tests]
    t0 = time.perf_counter()
    try:
        done = subprocess.run(command, cwd=tree, capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return -1, time.perf_counter() - t0, "timeout"
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    return done.returncode, time.perf_counter() - t0, lines[-1] if lines else done.stderr[-200:]


def check_snippets(mutants: tuple[Mutant, ...]) -> list[str]:
    problems = []
    for m in mutants:
        text = (REPO / m.path).read_text()
        for original, replacement in ((m.original, m.replacement), *m.more):
            count = text.count(original)
            if count != 1:
                problems.append(f"{m.name}: {original.strip()!r} occurs {count} times in {m.path} (the list is stale)")
            if original == replacement:
                problems.append(f"{m.name}: the replacement is the original")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-k", default="", help="only the mutants whose name contains this")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--jobs", type=int, default=2, help="mutants judged at once, each in its own copy")
    args = parser.parse_args(argv)
    mutants = tuple(m for m in MUTANTS if args.k in m.name)
    if not mutants:
        print(f"no mutant's name contains {args.k!r}")
        return 1
    if args.list:
        for m in mutants:
            print(f"{m.name:36s} {m.path}\n    {m.why}\n    caught by: {', '.join(m.tests)}")
        return 0
    problems = check_snippets(mutants)
    if problems:
        print("\n".join(problems))
        return 1
    t_start = time.perf_counter()
    jobs = max(1, min(args.jobs, len(mutants)))
    with tempfile.TemporaryDirectory(prefix="cuffguard-mutants-") as tmp:
        trees: queue.Queue[Path] = queue.Queue()
        for i in range(jobs):
            tree = Path(tmp) / f"repo{i}"
            copy_tree(tree)
            trees.put(tree)
        baseline = tuple(dict.fromkeys(t for m in mutants for t in m.tests))
        code, seconds, last = run_tests(Path(tmp) / "repo0", baseline)
        print(f"baseline ({len(baseline)} tests, unmutated): exit {code}, {seconds:.0f} s: {last}", flush=True)
        if code != 0:
            print("the unmutated tests fail: no mutant can be judged")
            return 1

        def judge(m: Mutant) -> tuple[Mutant, str, float, str]:
            tree = trees.get()
            try:
                target = tree / m.path
                original = target.read_text()
                mutated = original
                for before, after in ((m.original, m.replacement), *m.more):
                    mutated = mutated.replace(before, after)
                target.write_text(mutated)
                try:
                    code, seconds, last = run_tests(tree, m.tests)
                finally:
                    target.write_text(original)
            finally:
                trees.put(tree)
            verdict = {0: "MISSED", 1: "caught"}.get(code, f"ERROR (exit {code})")
            print(f"{verdict:8s} {m.name:36s} {seconds:5.0f} s  {last}", flush=True)
            return m, verdict, seconds, last

        with ThreadPoolExecutor(jobs) as pool:
            results = list(pool.map(judge, mutants))
    missed = [r for r in results if r[1] != "caught"]
    total = time.perf_counter() - t_start
    print(f"\n{len(results) - len(missed)} of {len(results)} mutants caught in {total:.0f} s")
    for m, verdict, _, _ in missed:
        print(f"  {verdict}: {m.name} ({m.path}): {m.why}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
