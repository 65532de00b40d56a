"""Benchmarks of the real-time budget of the safety core. Prints medians (and 99th percentiles) over
several runs, and ratios measured side by side in the same process.

    .venv/bin/python -m bench            # all, on the reference maps if ../shared is there, else the demo maps
    .venv/bin/python -m bench --quick    # fewer repetitions

The machine is shared and noisy: read medians, and compare ratios rather than absolute times across runs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from controller.maps import StrainMapSet
from controller.safety import SafetyField
from controller.zones import ZONE_METHODS, Ellipse, compute_zones, zone_metrics

REPO = Path(__file__).resolve().parents[1]
BATON = REPO.parent / "shared" / "reference" / "baton" / "strain_maps"


def load_maps() -> tuple[StrainMapSet, str]:
    if BATON.is_dir():
        return StrainMapSet.from_baton(BATON), "reference maps (shared/reference/baton)"
    return StrainMapSet.load(REPO / "profiles" / "demo" / "strainmaps.npz"), "demo maps (built-in model; no ../shared)"


def repeat(fn: Callable[[], object], runs: int) -> list[float]:
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def per_call_us(fn: Callable[[np.ndarray], object], inputs: np.ndarray) -> np.ndarray:
    """Time every call separately (perf_counter_ns); microseconds, (n,)."""
    t = np.empty(len(inputs))
    clock = time.perf_counter_ns
    for k, x in enumerate(inputs):
        t0 = clock()
        fn(x)
        t[k] = clock() - t0
    return t / 1000.0


def bench_zones(maps: StrainMapSet, runs: int) -> None:
    print(f"\n== zones of all {len(maps.ar)} maps at threshold 2.4 ({runs} runs; target <= 0.5 s for mvee)")
    medians = {}
    for method in ZONE_METHODS:
        times = repeat(lambda m=method: compute_zones(maps, 2.4, method=m), runs)  # type: ignore[misc]
        medians[method] = statistics.median(times)
        metrics = zone_metrics(maps, compute_zones(maps, 2.4, method=method))
        print(
            f"  {method:5s}: median {medians[method]:.3f} s (min {min(times):.3f}, max {max(times):.3f}); "
            f"{metrics.ellipses} ellipses; unsafe covered {metrics.unsafe_covered}/{metrics.unsafe_points}; "
            f"safe grid points inside zones {metrics.safe_inside} ({100 * metrics.safe_inside_fraction:.1f} %)"
        )
    print(f"  ratio tight / mvee: {medians['tight'] / medians['mvee']:.1f}")


def bench_reference(maps: StrainMapSet, n: int, runs: int) -> None:
    rng = np.random.default_rng(0)
    lo, hi = [max(-90.0, maps.ar[0]), -20.0, 0.0], [min(90.0, maps.ar[-1]), 160.0, 144.0]
    print(f"\n== SafetyField.reference, {n} random poses per run, {runs} runs (target median <= 50 us, p99 <= 150 us)")
    t_s = np.arange(0.0, 60.0, 0.001)  # a patient-like path: smooth, 1 kHz ticks, through zones
    path = np.column_stack(
        [-30 + 50 * np.sin(0.21 * t_s), 70 + 80 * np.sin(0.37 * t_s + 1.0), 72 + 70 * np.sin(0.53 * t_s + 2.0)]
    )
    for method in ZONE_METHODS:
        zones = compute_zones(maps, 2.4, method=method)
        for label, hysteresis in (("hysteresis on ", True), ("hysteresis off", False)):
            field = SafetyField(zones, hysteresis=hysteresis)
            med, p99 = [], []
            for _ in range(runs):
                poses = rng.uniform(lo, hi, size=(n, 3))
                t = per_call_us(field.reference, poses)
                med.append(float(np.median(t)))
                p99.append(float(np.percentile(t, 99)))
            print(
                f"  {method:5s} {label}: median {statistics.median(med):.1f} us, p99 {statistics.median(p99):.1f} us "
                f"(per run: medians {', '.join(f'{m:.1f}' for m in med)})"
            )
        field = SafetyField(zones)
        t = per_call_us(field.reference, path)
        field.reset()
        refs = [field.reference(a) for a in path]
        alpha = np.array([r.alpha for r in refs])
        error = np.linalg.norm(alpha - path, axis=1)
        jumps = np.linalg.norm(np.diff(alpha, axis=0), axis=1)
        path_step = float(np.median(np.linalg.norm(np.diff(path, axis=0), axis=1)))
        print(
            f"  {method:5s} smooth 60 s path at 1 kHz: median {np.median(t):.1f} us, "
            f"p99 {np.percentile(t, 99):.1f} us, "
            f"max {t.max():.0f} us; {100 * np.mean([r.unsafe for r in refs]):.0f} % of ticks guided; "
            f"largest reference step {jumps.max():.2f} deg per tick (path moves {path_step:.3f}); "
            f"largest |alpha_r - alpha| {error.max():.1f} deg"
        )


def bench_closest_point(runs: int, n: int = 20000) -> None:
    rng = np.random.default_rng(1)
    e = Ellipse.from_axes([60.0, 70.0], 35.0, 9.0, 0.4)
    pts = rng.uniform([10.0, 40.0], [110.0, 100.0], size=(n, 2))
    print(f"\n== closest boundary point, {n} points, {runs} runs")
    fast = [float(np.median(per_call_us(e.closest_boundary_point, pts))) for _ in range(runs)]
    brent = [float(np.median(per_call_us(e.closest_boundary_point_brent, pts))) for _ in range(runs)]
    print(f"  bracketed Newton (Ellipse.closest_boundary_point): median {statistics.median(fast):.2f} us")
    print(f"  Brent, thesis A.2 (closest_boundary_point_brent):  median {statistics.median(brent):.2f} us")
    print(f"  ratio Brent / Newton: {statistics.median(brent) / statistics.median(fast):.1f}")
    from controller.zones import closest_point_local

    a, b = e.semi_axes
    local = [(float(x), float(y)) for x, y in pts - e.center]
    t = per_call_us(lambda q: closest_point_local(a, b, q[0], q[1]), np.array(local))
    print(f"  per-tick kernel on floats (closest_point_local):  median {np.median(t):.2f} us")


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer runs and poses (a smoke test)")
    args = parser.parse_args()
    runs, n = (3, 20_000) if args.quick else (7, 100_000)
    maps, label = load_maps()
    print(f"cuffguard benchmarks on {label}")
    bench_zones(maps, runs)
    bench_reference(maps, n, 3 if not args.quick else 1)
    bench_closest_point(3)
    try:
        from bench.maps import bench_maps
    except ImportError:
        pass
    else:
        bench_maps(quick=args.quick)
    try:
        from bench.control import bench_control
    except ImportError:
        return
    bench_control(3 if not args.quick else 1, quick=args.quick)
    from bench.fri import bench_fri

    bench_fri(quick=args.quick)
    from bench.server import bench_server

    bench_server(5.0 if args.quick else 15.0)
    from bench.web import bench_web

    bench_web(3.0 if args.quick else 10.0, 1 if args.quick else 3)


if __name__ == "__main__":
    main()
