"""`cuffguard demo`, `cuffguard zones`, `cuffguard reference`: the safety core from the command line."""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from app.cli.common import UsageError, finite_float
from app.core.paths import profiles_dir
from controller.maps import StrainMapSet
from controller.zones import ZONE_METHODS


def _threshold(args: argparse.Namespace) -> float | dict[str, float]:
    if not args.tendon:
        return float(args.threshold)
    out: dict[str, float] = {}
    for item in args.tendon:
        name, sep, value = item.partition("=")
        if not sep:
            raise UsageError(f"--tendon takes NAME=PERCENT (e.g. supraspinatus=2.4), got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError as exc:
            raise UsageError(f"--tendon {item!r}: {value!r} is not a number") from exc
    return out


def _pick_maps(maps: StrainMapSet, ar_values: Sequence[float] | None) -> list[int]:
    if ar_values:
        return sorted({maps.map_index(a) for a in ar_values})
    n = len(maps.ar)
    return sorted({round(k * (n - 1) / 5) for k in range(6)})


def cmd_demo(args: argparse.Namespace) -> int:
    from app.figures import plot_zones
    from controller.safety import SafetyField
    from controller.zones import compute_zones, zone_metrics

    demo = profiles_dir() / "demo"
    patient = json.loads((demo / "patient.json").read_text(encoding="utf-8"))
    maps = StrainMapSet.load(demo / "strainmaps.npz")
    threshold = args.threshold if args.threshold is not None else float(patient.get("threshold_percent", 2.4))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"demo patient: {patient.get('name', 'demo')}; strain maps: {maps.meta.model} ({maps.meta.source})")
    grid = ", ".join(f"{n} {ax[0]:g}..{ax[-1]:g}" for n, ax in (("AR", maps.ar), ("PE", maps.pe), ("SE", maps.se)))
    print(f"  grid: {grid} deg; tendons: {', '.join(maps.tendons)}")
    for method in ZONE_METHODS:
        t0 = time.perf_counter()
        zones = compute_zones(maps, threshold, method=method)
        dt = time.perf_counter() - t0
        m = zone_metrics(maps, zones)
        print(
            f"zones ({method}, threshold {threshold} %): {m.ellipses} ellipses on {len(zones)} maps in {dt:.2f} s; "
            f"unsafe grid points covered {m.unsafe_covered}/{m.unsafe_points}; "
            f"safe grid points inside zones {100 * m.safe_inside_fraction:.1f} %"
        )
        zones.save(out / f"zones-{method}.json")
        title = f"{patient.get('name', 'demo')}: unsafe zones at {threshold} % ({method})"
        plot_zones(maps, zones, _pick_maps(maps, args.ar), out / f"zones-{method}.png", title=title)
    field = SafetyField(compute_zones(maps, threshold))
    rng = np.random.default_rng(0)
    lo = [max(field.rom.ar[0], maps.ar[0]), field.rom.pe[0], field.rom.se[0]]
    hi = [min(field.rom.ar[1], maps.ar[-1]), field.rom.pe[1], field.rom.se[1]]
    poses = rng.uniform(lo, hi, size=(2000, 3))
    t0 = time.perf_counter()
    unsafe = sum(field.reference(a).unsafe for a in poses)
    per_call = (time.perf_counter() - t0) / len(poses)
    print(f"safe reference: {unsafe} of {len(poses)} random poses guided; {1e6 * per_call:.1f} us per call (mean)")
    print(f"wrote {out}/zones-mvee.png, zones-tight.png and the zones as JSON")
    if args.session_s > 0:
        _demo_session(patient, demo / "strainmaps.npz", threshold, out, args.session_s)
    return 0


def _demo_session(patient: dict[str, object], maps_path: Path, threshold: float, out: Path, duration_s: float) -> None:
    """A short exp3 session of the demo patient in the MuJoCo stand-in (simulated faster than real time)."""
    from app.log_figure import plot_session
    from controller.control.backend_options import MujocoOptions
    from controller.control.config import PatientPlacement, SessionConfig
    from controller.control.guidance_metrics import describe
    from controller.control.log_reader import read_log, summarize
    from controller.control.session import run_session

    log_path = out / "session-exp3.mcap"
    log_path.unlink(missing_ok=True)  # the demo's own output: replaced on every run
    config = SessionConfig(
        patient=PatientPlacement.from_profile(patient, name=str(patient.get("id", "demo"))),
        maps_path=maps_path,
        threshold=threshold,
        backend=MujocoOptions(scenario="exp3"),
        duration_s=duration_s,
        realtime=False,
        log_path=log_path,
    )
    t0 = time.perf_counter()
    outcome = run_session(config)
    s = summarize(read_log(log_path))
    plot_session(read_log(log_path), out / "session-exp3.png")
    print(
        f"session (MuJoCo stand-in, exp3, {duration_s:g} s simulated in {time.perf_counter() - t0:.1f} s): "
        f"{outcome.ticks} ticks, ended by {outcome.reason}; unsafe {100 * s['fraction_unsafe']:.0f} % of the time; "
        f"max strain {s['max_strain_percent']:.2f} %"
    )
    print(describe(s["guidance"]))
    print(f"wrote {log_path} and session-exp3.png (cuffguard log summary {log_path})")


def cmd_zones(args: argparse.Namespace) -> int:
    from app.figures import plot_zones
    from controller.zones import compute_zones, zone_metrics

    maps = StrainMapSet.load(args.maps)
    zones = compute_zones(maps, _threshold(args), method=args.method)
    m = zone_metrics(maps, zones)
    if args.out:
        zones.save(args.out)
    if args.figure:
        plot_zones(maps, zones, _pick_maps(maps, args.ar), args.figure)
    print(
        f"{m.ellipses} zones on {len(zones)} maps; unsafe grid points covered {m.unsafe_covered}/{m.unsafe_points}; "
        f"safe grid points inside zones {m.safe_inside}/{m.safe_points} ({100 * m.safe_inside_fraction:.1f} %)"
    )
    return 0


def cmd_reference(args: argparse.Namespace) -> int:
    from controller.safety import SafetyField
    from controller.zones import ZoneSet

    field = SafetyField(ZoneSet.load(args.zones))
    r = field.reference([args.ar, args.pe, args.se])
    result = {
        "alpha_deg": [args.ar, args.pe, args.se],
        "reference_deg": r.alpha.tolist(),
        "unsafe": r.unsafe,
        "outside_rom": r.outside_rom,
        "maps": [
            {
                "index": m.index,
                "ar_deg": m.ar,
                "weight": m.weight,
                "safe_point_deg": m.point.tolist(),
                "unsafe": m.unsafe,
            }
            for m in r.maps
        ],
    }
    print(json.dumps(result, indent=2))
    return 0


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register `demo`, `zones` and `reference`."""
    demo = sub.add_parser("demo", help="show the safety core on the demo patient (zones, reference, figure)")
    demo.add_argument("--out", default="out/demo", help="folder for the figures and zone files (default: out/demo)")
    demo.add_argument("--threshold", type=finite_float, help="strain threshold in percent (default: the profile's)")
    demo.add_argument("--ar", type=finite_float, nargs="+", help="AR values (deg) of the maps to draw")
    demo.add_argument(
        "--session-s",
        type=finite_float,
        default=10.0,
        help="seconds of a simulated exp3 session to run and log (0: none; default 10)",
    )
    demo.set_defaults(func=cmd_demo)

    zones = sub.add_parser("zones", help="compute the unsafe zones of a map file for a threshold")
    zones.add_argument("maps", type=Path, help="a cuffguard strain-map file")
    zones.add_argument("--threshold", type=finite_float, default=2.4, help="percent, max over tendons (2.4)")
    zones.add_argument(
        "--tendon",
        action="append",
        metavar="NAME=PERCENT",
        help="a per-tendon threshold instead (repeatable), e.g. --tendon supraspinatus=2.0",
    )
    zones.add_argument(
        "--method",
        choices=ZONE_METHODS,
        default="mvee",
        help="mvee: one ellipse per cluster (thesis); tight: split loose ellipses (default mvee)",
    )
    zones.add_argument("--out", type=Path, help="write the zones as JSON")
    zones.add_argument("--figure", type=Path, help="write a PNG of some maps with their zones")
    zones.add_argument("--ar", type=finite_float, nargs="+", help="AR values (deg) of the maps to draw")
    zones.set_defaults(func=cmd_zones)

    ref = sub.add_parser("reference", help="the safe reference angles for one pose")
    ref.add_argument("zones", type=Path, help="a zone file (from `cuffguard zones --out`)")
    ref.add_argument("ar", type=finite_float, help="axial rotation (deg)")
    ref.add_argument("pe", type=finite_float, help="plane of elevation (deg)")
    ref.add_argument("se", type=finite_float, help="shoulder elevation (deg)")
    ref.set_defaults(func=cmd_reference)
