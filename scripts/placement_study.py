"""Where the robot stands: a kinematic placement study of the robot base relative to the patient's shoulder.

    .venv/bin/python scripts/placement_study.py [--explore-seeds 0-9] [--search-seeds 0-2] [--refine 3]
                                                [--top 6] [--json FILE] [--quick]

No simulation: for each candidate placement the script follows the shoulder poses that sessions visit with the
product's inverse kinematics and the null-space law's preference, and scores the joints' distance to their limits.

A placement is where the robot base stands in the patient's shoulder frame {S} (controller.shoulder: x to the
patient's left, medial, for the right shoulder; y backwards, posterior; z up; PE 90 points the upper arm along -y)
and how the base is turned about its own vertical axis (A1):

    azimuth_deg  direction of the base from the shoulder, seen from above: 0 straight in front of the patient
                 (-y of {S}), 90 to their side (lateral, -x of {S}), negative: in front and across the body
    distance_m   horizontal distance from the shoulder to the base's A1 axis, m
    height_m     how far the shoulder is above the base's mounting surface, m
    yaw_deg      the profile's R_base_shoulder = Rz(yaw_deg): the shoulder frame seen from the base, turned about
                 the vertical (turning the base alone only shifts joint A1)

so p_base_shoulder_m = -Rz(yaw) b, b = (-distance sin(azimuth), -distance cos(azimuth), -height) the base in {S}.
The demo profile (profiles/demo/patient.json: R_base_shoulder = I, p_base_shoulder_m = [0, 0.9, 0.8]) is azimuth 0,
distance 0.9 m, height 0.8 m, yaw 0.

The poses (shoulder angles [AR, PE, SE], deg):
- explore: the scenario's targets (controller.backends.scenarios, three sines per angle, seeded) over 120 s, as
  scripts/explore_seeds.py runs it; each seed a continuous path;
- exercises: the plans of every exercise scenario (flexion ... exp3, registration; seed 0), continuous paths;
- the range of motion (final table only): a grid over controller.safety.RangeOfMotion's default ranges, each pose
  solved on its own by RobotModel.ik (the product's seeds): the fraction the robot reaches.

Along a path the joints follow the brace as the session would: the first pose by RobotModel.ik (as the stand-in
starts a session: controller.backends.start_pose), that configuration the null-space posture q_p (the law's
default); then, every --step seconds, damped least squares from the last q to the new pose (the joints clipped to
their limits, as MuJoCo's limits stop them) and one step of the null-space law's overdamped self-motion over the
step: the law's joint-space torque tau_0 = K (q_p - q) + tau_limits + tau_align + tau_manip (its functions and
defaults, controller.control.null_space), projected on the self-motion, capped at the law's 5 Nm and divided by its
damping D (15 Nm s/rad). --no-null-space follows the paths by damped least squares alone. --start widest starts
each path from the IK solution of its start pose farthest from the joint limits instead (of the product's seeds and
40 random ones): a what-if for the start configuration, which the product takes from RobotModel.ik's first
converging seed. --only --placement AZ,D,H,YAW evaluates given placements without the search.

Figures over every sample of the paths: the fraction the joints could not follow (unreached: a residual above
1 mm or 0.01 rad, the arm held by joints at their limits), the fraction clear (followed with every joint at least
5 deg from its limits), the fraction with a wrist joint (A5-A7) within 5 deg of a limit, each joint's smallest
distance to a limit over the followed samples (deg), and the smallest manipulability sqrt(det(J J^T)) of the arm
frame. The search maximises
    score = clear % of the samples (explore and exercises together) - 5 per decade of manipulability below 0.005
over a grid of placements, then refines the best --refine of them with SciPy's Nelder-Mead (the score is a count,
piecewise constant: the refinement is a local search, not a proof of optimality). The final table evaluates the
current placement and the best distinct ones on every explore seed, reports how much of the default range of
motion RobotModel.ik reaches, and the worst score of the placement moved by +-5 deg of azimuth and +-3 cm of
distance and height (the clinic will not place the robot to the centimetre; the product's IK picks its start
configuration, and a small move can change which). Candidate placements are bounded to where a robot can stand
beside a seated patient: distance 0.5 to 1.2 m, height 0.2 to 1.1 m, azimuth -30 to 120 deg. Nothing checks
collisions of the robot's links with the patient or the chair.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "scripts"))  # the explore runs' own seed-list argument

from explore_seeds import seeds  # noqa: E402

from controller.backends.exercises import EXERCISES  # noqa: E402
from controller.backends.scenarios import get_scenario  # noqa: E402
from controller.control.null_space import (  # noqa: E402
    NullSpaceConfig,
    alignment_torque,
    joint_limit_torque,
    log_manipulability_gradient,
)
from controller.errors import RobotError  # noqa: E402
from controller.robot import Q_LOWER, Q_UPPER, IkOptions, RobotModel  # noqa: E402
from controller.rotations import rot_z  # noqa: E402
from controller.safety import RangeOfMotion  # noqa: E402
from controller.shoulder import ShoulderFrame  # noqa: E402

WRIST = slice(4, 7)  # A5, A6, A7 (0-based 4..6)
REACHED_POS_M, REACHED_ROT_RAD = 1e-3, 1e-2
CLEAR_DEG = 5.0  # a sample is clear when every joint is at least this far from its limits
W_FLOOR, W_PENALTY = 0.005, 5.0  # the score loses W_PENALTY points per decade of manipulability below W_FLOOR
BOUNDS = {"azimuth_deg": (-30.0, 120.0), "distance_m": (0.5, 1.2), "height_m": (0.2, 1.1), "yaw_deg": (-180.0, 180.0)}


class Placement(NamedTuple):
    """The robot base in the shoulder frame (module docstring): azimuth_deg, distance_m, height_m, yaw_deg."""

    azimuth_deg: float
    distance_m: float
    height_m: float
    yaw_deg: float

    def base_in_shoulder_m(self) -> np.ndarray:
        """(3,) m: the base origin in {S}."""
        a = math.radians(self.azimuth_deg)
        return np.array([-self.distance_m * math.sin(a), -self.distance_m * math.cos(a), -self.height_m])

    def profile_fields(self) -> tuple[np.ndarray, np.ndarray]:
        """(R_base_shoulder (3, 3), p_base_shoulder_m (3,)): the patient.json fields of this placement."""
        R = rot_z(math.radians(self.yaw_deg))
        return R, -R @ self.base_in_shoulder_m()

    @classmethod
    def from_profile(cls, R_base_shoulder: Sequence[Sequence[float]], p_base_shoulder_m: Sequence[float]) -> Placement:
        """The placement of a profile's fields; ValueError unless R_base_shoulder is a turn about the vertical."""
        R, p = np.asarray(R_base_shoulder, dtype=float), np.asarray(p_base_shoulder_m, dtype=float)
        if R.shape != (3, 3) or p.shape != (3,) or abs(R[2, 2] - 1.0) > 1e-9:
            raise ValueError(f"R_base_shoulder must be a rotation about z (the vertical), got {R.tolist()}")
        b = -R.T @ p
        return cls(
            math.degrees(math.atan2(-b[0], -b[1])), float(math.hypot(b[0], b[1])), float(-b[2]),
            math.degrees(math.atan2(R[1, 0], R[0, 0])),
        )  # fmt: skip

    def within_bounds(self) -> bool:
        return all(lo <= v <= hi for v, (lo, hi) in zip(self, BOUNDS.values(), strict=True))

    def label(self) -> str:
        return f"az {self.azimuth_deg:5.1f}  d {self.distance_m:.2f}  h {self.height_m:.2f}  yaw {self.yaw_deg:6.1f}"


class Path_(NamedTuple):
    """One continuous path of shoulder poses: its name, alpha (n, 3) deg [AR, PE, SE] and the time step (s)."""

    name: str
    alpha_deg: np.ndarray
    step_s: float


def explore_paths(seeds: Sequence[int], duration_s: float, step_s: float) -> list[Path_]:
    t = np.arange(0.0, duration_s + 1e-9, step_s)
    return [Path_(f"explore/{s}", np.array([get_scenario("explore", s).target(x) for x in t]), step_s) for s in seeds]


def exercise_paths(step_s: float) -> list[Path_]:
    out = []
    for name in EXERCISES:
        sc = get_scenario(name, 0)
        t = np.arange(0.0, sc.duration_s + 1e-9, step_s)
        out.append(Path_(name, np.array([sc.target(x) for x in t]), step_s))
    return out


class PathFigures(NamedTuple):
    """One path: min_margin_deg (7,), each joint's smallest distance to a limit over the reached samples; w_min;
    n samples, reached (followed), clear (reached, every joint CLEAR_DEG or more from its limits), wrist_near
    (reached, a wrist joint closer than CLEAR_DEG)."""

    min_margin_deg: np.ndarray
    w_min: float
    n: int
    reached: int
    clear: int
    wrist_near: int


class Follower:
    """Follows paths of brace poses with the product's IK and the null-space law's preference (module docstring)."""

    def __init__(self, robot: RobotModel, null_space: bool, start: str = "product") -> None:
        self.robot = robot
        self.null_space = null_space
        self.start = start
        self.c = NullSpaceConfig()
        self.margin = math.radians(self.c.limit_margin_deg)
        self.align = math.radians(self.c.alignment_margin_deg)
        self.eye6 = np.eye(6) * 1e-3**2  # the product's IK damping

    def _error(self, q: np.ndarray, R_t: np.ndarray, p_t: np.ndarray) -> np.ndarray:
        R, p = self.robot.arm_pose(q)
        return np.concatenate((p_t - p, pin.log3(R_t @ R.T)))

    def _track(self, q: np.ndarray, R_t: np.ndarray, p_t: np.ndarray, iters: int = 15) -> tuple[np.ndarray, bool]:
        """Damped least squares from q to the pose, a joint at its limit that the step would push further held
        there (its column dropped, the others move: as a joint stop does), the joints clipped; (q, reached)."""
        for _ in range(iters):
            e = self._error(q, R_t, p_t)
            if np.linalg.norm(e[:3]) < 1e-5 and np.linalg.norm(e[3:]) < 1e-5:
                break
            J = self.robot.arm_jacobian(q)
            held = np.zeros(7, dtype=bool)
            for _ in range(7):
                Jh = J * ~held  # (6, 7) the held joints' columns zeroed
                dq = Jh.T @ np.linalg.solve(Jh @ Jh.T + self.eye6, e)
                pushed = ((q <= Q_LOWER + 1e-9) & (dq < 0)) | ((q >= Q_UPPER - 1e-9) & (dq > 0))
                if not (pushed & ~held).any():
                    break
                held |= pushed
            peak = float(np.abs(dq).max())
            if peak > 0.3:
                dq *= 0.3 / peak
            q = np.clip(q + dq, Q_LOWER, Q_UPPER)
        e = self._error(q, R_t, p_t)
        return q, bool(np.linalg.norm(e[:3]) < REACHED_POS_M and np.linalg.norm(e[3:]) < REACHED_ROT_RAD)

    def _self_motion_step(self, q: np.ndarray, q_p: np.ndarray, step_s: float) -> np.ndarray:
        """One step of the law's overdamped self-motion: the null-space part of tau_0 (no damping term: at the
        quasi-static speed the damping is the D that divides), capped as the law caps tau_ns, over step_s."""
        c = self.c
        J = self.robot.arm_jacobian(q)
        tau0 = c.stiffness_nm_rad * (q_p - q)
        tau0 += joint_limit_torque(q, Q_LOWER, Q_UPPER, self.margin, c.limit_stiffness_nm_rad)
        tau0 += alignment_torque(q, self.align, c.alignment_stiffness_nm_rad)
        w, grad = log_manipulability_gradient(J)
        if w < c.manipulability_min:
            tau0 += c.manipulability_gain_nm * math.log(c.manipulability_min / max(w, 1e-12)) * grad
        n = np.linalg.svd(J)[2][-1]  # (7,) unit self-motion direction
        tau_ns = n * float(n @ tau0)
        peak = float(np.abs(tau_ns).max())
        if peak > c.torque_max_nm:
            tau_ns *= c.torque_max_nm / peak
        return np.clip(q + tau_ns / c.damping_nm_s_rad * step_s, Q_LOWER, Q_UPPER)

    def widest_start(self, R0: np.ndarray, p0: np.ndarray, tries: int = 40) -> np.ndarray:
        """Of the IK solutions of the start pose from the product's seeds and `tries` random ones (a fixed
        generator), the one with the largest smallest distance of any joint to its limits (--start widest: what
        a start-pose IK that chose among the arm's configurations would give; not the product's)."""
        rng = np.random.default_rng(0)
        best, best_margin = None, -np.inf
        for q0 in [None, *rng.uniform(Q_LOWER, Q_UPPER, size=(tries, 7))]:
            try:
                q = self.robot.ik(R0, p0, q0=q0, options=IkOptions(max_iter=100))
            except RobotError:
                continue
            margin = float(np.minimum(q - Q_LOWER, Q_UPPER - q).min())
            if margin > best_margin:
                best, best_margin = q, margin
        if best is None:
            raise RobotError("start pose unreachable")
        return best

    def follow(self, shoulder: ShoulderFrame, path: Path_) -> PathFigures:
        """Follow one path from its start configuration (module docstring; --start)."""
        alpha_deg = path.alpha_deg
        margins = np.full(7, np.inf)
        w_min, reached, clear, wrist_near = np.inf, 0, 0, 0
        try:
            R0, p0 = shoulder.ee_pose(alpha_deg[0])
            q = self.robot.ik(R0, p0) if self.start == "product" else self.widest_start(R0, p0)
        except RobotError:
            return PathFigures(np.full(7, np.nan), 0.0, len(alpha_deg), 0, 0, 0)
        q_p = q.copy()
        for alpha in alpha_deg:
            R_t, p_t = shoulder.ee_pose(alpha)
            if self.null_space:
                q = self._self_motion_step(q, q_p, path.step_s)
            q, ok = self._track(q, R_t, p_t)
            if not ok:
                continue
            reached += 1
            m = np.degrees(np.minimum(q - Q_LOWER, Q_UPPER - q))  # (7,) deg
            margins = np.minimum(margins, m)
            clear += bool(m.min() >= CLEAR_DEG)
            wrist_near += bool(m[WRIST].min() < CLEAR_DEG)
            J = self.robot.arm_jacobian(q)
            w_min = min(w_min, math.sqrt(max(float(np.linalg.det(J @ J.T)), 0.0)))
        return PathFigures(margins, float(w_min), len(alpha_deg), reached, clear, wrist_near)


class Figures(NamedTuple):
    """One placement over a set of paths: per-joint smallest margins (7,) deg over the reached samples, their
    wrist (A5-A7) and all-joint minima, w_min; the fractions of samples unreached, clear and with the wrist near a
    limit (PathFigures); the score (module docstring) and the path with the smallest margin."""

    margin_deg: np.ndarray
    wrist_deg: float
    all_deg: float
    w_min: float
    unreached: float
    clear: float
    wrist_near: float
    score: float
    worst_path: str

    def as_dict(self) -> dict[str, Any]:
        return {**self._asdict(), "margin_deg": np.round(self.margin_deg, 2).tolist()}


def evaluate(follower: Follower, placement: Placement, paths: Sequence[Path_], length_m: float) -> Figures:
    R, p = placement.profile_fields()
    shoulder = ShoulderFrame(R, p, length_m)
    margin, w_min, worst, worst_name = np.full(7, np.inf), np.inf, np.inf, ""
    n = reached = clear = wrist_near = 0
    for path in paths:
        f = follower.follow(shoulder, path)
        n, reached, clear, wrist_near = n + f.n, reached + f.reached, clear + f.clear, wrist_near + f.wrist_near
        if f.reached:
            margin, w_min = np.minimum(margin, f.min_margin_deg), min(w_min, f.w_min)
            if f.min_margin_deg.min() < worst:
                worst, worst_name = float(f.min_margin_deg.min()), path.name
    if not reached:
        return Figures(np.full(7, np.nan), math.nan, math.nan, 0.0, 1.0, 0.0, 0.0, -100.0, "all")
    n = max(n, 1)
    score = 100.0 * clear / n - W_PENALTY * max(0.0, math.log10(W_FLOOR / max(w_min, 1e-9)))
    return Figures(
        margin, float(margin[WRIST].min()), float(margin.min()), float(w_min), 1.0 - reached / n, clear / n,
        wrist_near / n, score, worst_name,
    )  # fmt: skip


def rom_reach(robot: RobotModel, placement: Placement, length_m: float, steps_deg: Sequence[float]) -> float:
    """The fraction of a grid over RangeOfMotion()'s ranges (steps AR, PE, SE deg) that RobotModel.ik reaches."""
    R, p = placement.profile_fields()
    shoulder = ShoulderFrame(R, p, length_m)
    rom = RangeOfMotion()
    grids = [np.arange(lo, hi + 1e-9, s) for (lo, hi), s in zip(rom, steps_deg, strict=True)]
    options = IkOptions(max_iter=100)
    ok = total = 0
    for ar in grids[0]:
        for pe in grids[1]:
            for se in grids[2]:
                total += 1
                try:
                    robot.ik(*shoulder.ee_pose([ar, pe, se]), options=options)
                    ok += 1
                except RobotError:
                    pass
    return ok / total


def grid(args: argparse.Namespace) -> Iterator[Placement]:
    for az in args.azimuths:
        for d in args.distances:
            for h in args.heights:
                for yaw in args.yaws:
                    yield Placement(az, d, h, yaw)


def refine(evaluate_one: Any, start: Placement, max_evals: int) -> Placement:
    """Nelder-Mead on the score from start, out-of-bounds placements scored -1000."""
    scale = np.array([10.0, 0.08, 0.08, 20.0])  # initial simplex: deg, m, m, deg

    def cost(x: np.ndarray) -> float:
        p = Placement(*(float(v) for v in x))
        return 1000.0 if not p.within_bounds() else -evaluate_one(p).score

    x0 = np.array(start, dtype=float)
    simplex = np.vstack([x0] + [x0 + np.eye(4)[i] * scale[i] for i in range(4)])
    res = minimize(cost, x0, method="Nelder-Mead", options={"initial_simplex": simplex, "maxfev": max_evals})
    return Placement(*(float(v) for v in res.x))


def neighbours(p: Placement) -> list[Placement]:
    """p moved by +-5 deg of azimuth, +-3 cm of distance and of height (within the bounds)."""
    moves = [(5.0, 0, 0), (-5.0, 0, 0), (0, 0.03, 0), (0, -0.03, 0), (0, 0, 0.03), (0, 0, -0.03)]
    out = [Placement(p.azimuth_deg + a, p.distance_m + d, p.height_m + h, p.yaw_deg) for a, d, h in moves]
    return [x for x in out if x.within_bounds()]


class Row(NamedTuple):
    name: str
    placement: Placement
    explore: Figures
    exercises: Figures
    rom_reached: float
    search_score: float
    worst_neighbour_score: float


def table(rows: Sequence[Row]) -> str:
    head = (
        "| placement | azimuth deg | distance m | height m | yaw deg | p_base_shoulder_m "
        "| explore: clear % | unreached % | wrist within 5 deg % | smallest wrist margin deg "
        "| smallest margin deg (joint) | min manip. | exercises: clear % | unreached % | smallest margin deg (joint) "
        "| range of motion reached % "
        "| score (search paths) | worst score moved |\n|" + "---|" * 18
    )
    lines = [head]
    for r in rows:
        pl, ex, er = r.placement, r.explore, r.exercises
        p = pl.profile_fields()[1]
        j_ex = int(np.nanargmin(ex.margin_deg)) + 1 if np.isfinite(ex.all_deg) else 0
        j_er = int(np.nanargmin(er.margin_deg)) + 1 if np.isfinite(er.all_deg) else 0
        lines.append(
            f"| {r.name} | {pl.azimuth_deg:.1f} | {pl.distance_m:.2f} | {pl.height_m:.2f} | {pl.yaw_deg:.1f} "
            f"| [{p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}] | {100 * ex.clear:.1f} | {100 * ex.unreached:.1f} "
            f"| {100 * ex.wrist_near:.1f} | {ex.wrist_deg:.1f} | {ex.all_deg:.1f} (A{j_ex}) | {ex.w_min:.4f} "
            f"| {100 * er.clear:.1f} | {100 * er.unreached:.1f} | {er.all_deg:.1f} (A{j_er}) "
            f"| {100 * r.rom_reached:.0f} | {r.search_score:.1f} | {r.worst_neighbour_score:.1f} |"
        )
    return "\n".join(lines)


def floats(text: str) -> list[float]:
    """'a:b:s' (inclusive) or 'x,y,z' -> the values."""
    if ":" in text:
        lo, hi, step = (float(v) for v in text.split(":"))
        if step <= 0 or hi < lo:
            raise argparse.ArgumentTypeError(f"{text!r}: want low:high:step with step > 0 and high >= low")
        return [round(float(v), 6) for v in np.arange(lo, hi + step / 2, step)]
    return [float(v) for v in text.split(",")]


def placement_arg(text: str) -> Placement:
    """'az,d,h,yaw' -> a Placement within BOUNDS."""
    try:
        p = Placement(*(float(v) for v in text.split(",")))
    except (TypeError, ValueError) as exc:
        raise argparse.ArgumentTypeError(f"want azimuth_deg,distance_m,height_m,yaw_deg, got {text!r}") from exc
    if not p.within_bounds():
        raise argparse.ArgumentTypeError(f"{text!r} is outside the bounds {BOUNDS}")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 2)[2],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--profile", type=Path, default=REPO / "profiles" / "demo" / "patient.json",
                        help="the current placement and the upper-arm length (default the demo profile)")  # fmt: skip
    parser.add_argument("--explore-seeds", type=seeds, default=list(range(10)), help="final table (default 0-9)")
    parser.add_argument("--search-seeds", type=seeds, default=[0, 1], help="grid and refinement (default 0-1)")
    parser.add_argument("--duration", type=float, default=120.0, help="explore seconds per seed (default 120)")
    parser.add_argument("--step", type=float, default=0.1, help="s between samples, final table (default 0.1)")
    parser.add_argument("--search-step", type=float, default=0.2, help="s between samples, search (default 0.2)")
    parser.add_argument("--azimuths", type=floats, default=floats("-30:90:30"), help="grid, deg (default -30:90:30)")
    parser.add_argument("--distances", type=floats, default=floats("0.6:1.1:0.125"), help="grid, m (0.6:1.1:0.125)")
    parser.add_argument("--heights", type=floats, default=floats("0.35:1.0:0.16"), help="grid, m (0.35:1.0:0.16)")
    parser.add_argument("--yaws", type=floats, default=[0.0], help="grid, deg (default 0; refined after)")
    parser.add_argument("--refine", type=int, default=3, help="Nelder-Mead from the best N of the grid (default 3)")
    parser.add_argument("--max-evals", type=int, default=40, help="evaluations per refinement (default 40)")
    parser.add_argument("--top", type=int, default=6, help="placements in the final table (default 6)")
    parser.add_argument("--rom-steps", type=floats, default=[30.0, 20.0, 20.0],
                        help="range-of-motion grid steps AR,PE,SE deg (default 30,20,20)")  # fmt: skip
    parser.add_argument("--no-null-space", action="store_true", help="follow the paths without the law's preference")
    parser.add_argument("--start", choices=("product", "widest"), default="product",
                        help="each path's start configuration: the product's IK (default), or the widest-margin IK "
                        "solution of its start pose (a what-if)")  # fmt: skip
    parser.add_argument("--placement", type=placement_arg, action="append",
                        help="AZ,D,H,YAW: evaluate this placement too (repeatable)")  # fmt: skip
    parser.add_argument("--only", action="store_true", help="no grid or refinement: the current and --placement ones")
    parser.add_argument("--quick", action="store_true", help="a small grid, 1 search seed, 2 final seeds (a check)")
    parser.add_argument("--json", type=Path, help="write every evaluated placement and the final table here")
    args = parser.parse_args(argv)
    if args.step <= 0 or args.search_step <= 0 or args.duration <= 0:
        parser.error("--step, --search-step and --duration must be positive")
    if args.quick:
        args.azimuths, args.distances, args.heights = [0.0, 45.0], [0.9], [0.8]
        args.search_seeds, args.explore_seeds, args.refine, args.max_evals = [0], [0, 1], 1, 10

    profile = json.loads(args.profile.read_text())
    length = float(profile["upper_arm_length_m"])
    current = Placement.from_profile(profile["R_base_shoulder"], profile["p_base_shoulder_m"])
    robot = RobotModel()
    follower = Follower(robot, not args.no_null_space, args.start)
    search_paths = explore_paths(args.search_seeds, args.duration, args.search_step)
    search_paths += exercise_paths(args.search_step)
    evaluated: dict[Placement, Figures] = {}

    def evaluate_one(p: Placement) -> Figures:
        if p not in evaluated:
            evaluated[p] = evaluate(follower, p, search_paths, length)
        return evaluated[p]

    candidates = [] if args.only else [p for p in grid(args) if p.within_bounds()]
    print(f"grid: {len(candidates)} placements x {len(search_paths)} paths (explore seeds {args.search_seeds}, "
          f"every exercise), step {args.search_step} s", file=sys.stderr)  # fmt: skip
    t0 = time.perf_counter()
    for k, p in enumerate([current, *candidates], 1):
        f = evaluate_one(p)
        print(f"  [{k}/{len(candidates) + 1}] {p.label()}  score {f.score:5.1f}  clear {100 * f.clear:5.1f} %  "
              f"unreached {100 * f.unreached:4.1f} %  wrist near {100 * f.wrist_near:4.1f} %  "
              f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)  # fmt: skip
    for p in args.placement or []:
        evaluate_one(p)
    best = [] if args.only else sorted(evaluated, key=lambda p: -evaluated[p].score)[: args.refine]
    for k, start in enumerate(best, 1):
        print(f"refine {k}/{len(best)} from {start.label()} (score {evaluated[start].score:.1f})", file=sys.stderr)
        p = refine(evaluate_one, start, args.max_evals)
        f = evaluate_one(p)
        print(f"  -> {p.label()}  score {f.score:5.1f}  ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)

    ranked = [p for p in sorted(evaluated, key=lambda p: -evaluated[p].score) if p != current]
    chosen: list[Placement] = []
    for p in ranked:  # distinct placements only (refinements end near each other)
        if all(abs(p.azimuth_deg - c.azimuth_deg) > 3 or abs(p.distance_m - c.distance_m) > 0.03
               or abs(p.height_m - c.height_m) > 0.03 or abs(p.yaw_deg - c.yaw_deg) > 5 for c in chosen):  # fmt: skip
            chosen.append(p)
        if len(chosen) == args.top:
            break
    print(f"final: explore seeds {args.explore_seeds} and every exercise, range of motion every "
          f"{args.rom_steps} deg, moved placements, for {len(chosen) + 1} placements", file=sys.stderr)  # fmt: skip
    final_explore = explore_paths(args.explore_seeds, args.duration, args.step)
    final_exercise = exercise_paths(args.step)
    rows: list[Row] = []
    for k, (name, p) in enumerate([("current (demo)", current)] + [(f"#{i + 1}", p) for i, p in enumerate(chosen)]):
        print(f"  [{k + 1}/{len(chosen) + 1}] {name}: {p.label()}", file=sys.stderr, flush=True)
        moved = min(evaluate_one(x).score for x in neighbours(p))
        ex, er = evaluate(follower, p, final_explore, length), evaluate(follower, p, final_exercise, length)
        rows.append(Row(name, p, ex, er, rom_reach(robot, p, length, args.rom_steps), evaluate_one(p).score, moved))
    print(f"\n{'with' if follower.null_space else 'without'} the null-space law's preference, start {args.start}, "
          f"step {args.step} s, "
          f"explore seeds {args.explore_seeds[0]}-{args.explore_seeds[-1]} x {args.duration:g} s; "
          f"{len(evaluated)} placements evaluated in {time.perf_counter() - t0:.0f} s\n")  # fmt: skip
    print(table(rows))
    print("\nper-joint smallest margin over explore, deg (A1..A7):")
    for r in rows:
        print(f"  {r.name:15s} {np.round(r.explore.margin_deg, 1).tolist()}")
    if args.json:
        final = [
            {"name": r.name, "placement": r.placement._asdict(),
             "profile_R_base_shoulder": r.placement.profile_fields()[0].tolist(),
             "profile_p_base_shoulder_m": r.placement.profile_fields()[1].tolist(), "explore": r.explore.as_dict(),
             "exercises": r.exercises.as_dict(), "rom_reached": r.rom_reached, "search_score": r.search_score,
             "worst_neighbour_score": r.worst_neighbour_score}
            for r in rows
        ]  # fmt: skip
        evaluated_out = [{"placement": p._asdict(), **f.as_dict()} for p, f in evaluated.items()]
        args.json.write_text(json.dumps({"final": final, "evaluated": evaluated_out}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
