"""Strain-map generation benchmark: poses per second in one process, and the full reference grid
(48 x 45 x 36 = 77,760 poses, activation 0, wrap check on, 2 workers) of the built-in model with the vectorised
equilibrium (the default) against OpenSim's per-pose equilibrium (the path before it; since the same change
its wrap check is batched per slice too, so the ratio understates the gain over the old code), side by side,
with the largest difference between the two sets of maps and whether they have the same invalid poses.

    .venv/bin/python -m bench.maps [--quick] [--runs N]     (also run by `python -m bench`)

The full grid alternates the two paths, N runs each (default 3), and prints both medians and their ratio.
--quick times one AR slice per path and extrapolates the full grid (marked "estimated").
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from controller.biomech import BUILTIN, DEFAULT_AXES, GenerationRequest, ModelSpec, StrainEvaluator, generate
from controller.biomech.grid import parse_axis
from controller.biomech.options import Equilibrium

# the generic Thoracoscapular model the built-in one is derived from (../shared, optional): the same strains
GENERIC_MODEL = Path(__file__).resolve().parents[2] / "shared/reference/tsm/ThoracoscapularShoulderModel.osim"
PATHS: tuple[tuple[Equilibrium, str], ...] = (
    ("vectorised", "vectorised equilibrium"),
    ("opensim", "OpenSim equilibrium  "),
)  # (ModelSpec.equilibrium, label)


def _models() -> list[tuple[str, ModelSpec]]:
    out = [("built-in", ModelSpec(model=BUILTIN))]
    if GENERIC_MODEL.is_file():
        out.insert(0, ("generic  ", ModelSpec(model=str(GENERIC_MODEL))))
    return out


def _slice_rate(spec: ModelSpec, pe: np.ndarray, se: np.ndarray) -> float:
    ev = StrainEvaluator(spec)
    t0 = time.perf_counter()
    ev.slice(0.0, pe, se, 0.0)
    return len(pe) * len(se) / (time.perf_counter() - t0)


def _children_cpu_s() -> float:
    """CPU seconds (user + system) of the finished child processes (the workers, once the pool is shut down)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def bench_maps(quick: bool = False, workers: int = 2, runs: int = 3) -> None:
    ar, pe, se = (parse_axis(n, DEFAULT_AXES[n]) for n in ("ar", "pe", "se"))
    n_grid = len(ar) * len(pe) * len(se)
    print(f"\n== strain-map generation (full grid {n_grid} poses; target <= 10 s with the wrap check on)")
    rates: dict[str, float] = {}
    for label, spec in _models():
        for method, method_label in PATHS:
            for wrap_label, tol in (("wrap check on ", spec.wrap_tolerance), ("wrap check off", None)):
                rate = _slice_rate(spec._replace(equilibrium=method, wrap_tolerance=tol), pe, se)
                print(f"  {label:9s} {method_label} {wrap_label}: {rate:6.0f} poses/s in one process")
                if label == "built-in" and tol is not None:
                    rates[method] = rate
    ev = StrainEvaluator(ModelSpec(model=BUILTIN))
    t0 = time.perf_counter()
    for k in range(300):
        s = ev._set_pose((0.0, float(pe[k % len(pe)]), float(se[k % len(se)])))
        [m.getLength(s) for m in ev._muscles]
    print(
        f"  built-in  path lengths only (no equilibrium, no wrap check): {300 / (time.perf_counter() - t0):.0f} poses/s"
    )
    if quick:
        est = {m: n_grid / rates[m] / workers for m, _ in PATHS}
        print(
            f"  built-in  full grid, {workers} workers, wrap check on: estimated {est['vectorised']:.1f} s vectorised,"
            f" {est['opensim']:.1f} s OpenSim equilibrium (ratio {est['opensim'] / est['vectorised']:.1f})"
        )
        return
    times: dict[str, list[float]] = {m: [] for m, _ in PATHS}
    cpu: dict[str, list[float]] = {m: [] for m, _ in PATHS}  # the workers' CPU seconds: steadier than wall time
    maps = {}
    for _ in range(runs):  # alternating, so that a noisy neighbour slows both alike
        for method, _label in PATHS:
            with tempfile.TemporaryDirectory() as d:
                request = GenerationRequest(ModelSpec(model=BUILTIN, equilibrium=method), ar, pe, se)
                t0, c0 = time.perf_counter(), _children_cpu_s()
                maps[method] = generate(request, Path(d) / "maps.npz", workers=workers, progress=False)[0]
                times[method].append(time.perf_counter() - t0)
                cpu[method].append(_children_cpu_s() - c0)
    med = {m: statistics.median(t) for m, t in times.items()}
    med_cpu = {m: statistics.median(t) for m, t in cpu.items()}
    for method, method_label in PATHS:
        runs_text = ", ".join(f"{t:.1f}" for t in times[method])
        print(
            f"  built-in  full grid, {workers} workers, wrap check on, {method_label}: median {med[method]:.1f} s"
            f" ({n_grid / med[method]:.0f} poses/s; runs {runs_text} s; workers' CPU median {med_cpu[method]:.1f} s)"
        )
    print(
        f"  ratio OpenSim equilibrium / vectorised: {med['opensim'] / med['vectorised']:.1f} (wall),"
        f" {med_cpu['opensim'] / med_cpu['vectorised']:.1f} (workers' CPU)"
    )
    fast, ref = maps["vectorised"], maps["opensim"]
    same = bool(np.array_equal(fast.valid, ref.valid))
    diff = float(np.max(np.abs(fast.strain - ref.strain)[ref.valid]))
    print(f"  the two paths' maps: max |difference| {diff:.1e} % strain, same invalid poses: {same}")


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.maps", description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    bench_maps(args.quick, runs=args.runs)


if __name__ == "__main__":
    main()
