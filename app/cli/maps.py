"""`cuffguard maps ...`: strain-map files: describe, import, generate from OpenSim, compare, validate."""

from __future__ import annotations

import argparse
import json
import re
import signal
import sys
from pathlib import Path
from typing import Any

from app.cli.common import UsageError, finite_float
from controller.biomech.options import COMBINE_METHODS, DEFAULT_COMBINE, DEFAULT_EQUILIBRIUM, EQUILIBRIUM_METHODS
from controller.maps import StrainMapSet


def cmd_maps_info(args: argparse.Namespace) -> int:
    levels = StrainMapSet.load_levels(args.file)
    maps = levels[0]
    combined = maps.combined()
    info: dict[str, Any] = {
        "file": str(args.file),
        "grid_deg": {
            name: {"start": float(ax[0]), "stop": float(ax[-1]), "step": float(ax[1] - ax[0]), "n": len(ax)}
            for name, ax in (("ar", maps.ar), ("pe", maps.pe), ("se", maps.se))
        },
        "tendons": {
            t: {"min": float(maps.strain[..., k].min()), "max": float(maps.strain[..., k].max())}
            for k, t in enumerate(maps.tendons)
        },
        "combined_max": float(combined.max()),
        "activations": [s.meta.activation for s in levels],
        "invalid_poses": [s.n_invalid for s in levels],
        "meta": maps.meta.model_dump(),
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    g = info["grid_deg"]
    print(f"{args.file}: {maps.meta.source} maps, model {maps.meta.model!r}")
    for name in ("ar", "pe", "se"):
        print(f"  {name.upper()}: {g[name]['start']:g}..{g[name]['stop']:g} step {g[name]['step']:g} ({g[name]['n']})")
    for level in levels:
        meta = level.meta
        print(
            f"  activation {meta.activation:g}, speed {meta.speed:g} deg/s, load {meta.load:g} N, created"
            f" {meta.created}; {level.n_invalid} invalid pose(s)"
        )
        for k, t in enumerate(level.tendons):
            print(f"    {t}: {level.strain[..., k].min():.2f}..{level.strain[..., k].max():.2f} % strain")
    return 0


def cmd_maps_import_baton(args: argparse.Namespace) -> int:
    maps = StrainMapSet.from_baton(args.folder)
    maps.save(args.out)
    print(f"wrote {args.out}: {maps.strain.shape[:3]} poses x {len(maps.tendons)} tendons")
    return 0


def cmd_maps_generate(args: argparse.Namespace) -> int:
    from controller.biomech import (
        DEFAULT_AXES,
        CoordinateMap,
        GenerationRequest,
        ModelSpec,
        TendonGroups,
        generate,
        parse_activations,
    )
    from controller.biomech.checkpoint import Checkpoint
    from controller.biomech.grid import parse_axis

    model = args.model if args.model == "built-in" else str(Path(args.model))
    spec = ModelSpec(
        model=model,
        coordinates=CoordinateMap(*_names(args.coordinates, 3, "--coordinates")),
        groups=TendonGroups.create(_groups(args.groups), args.combine),
        other_coordinates=tuple(_assignment(a) for a in args.set),
        upper_arm_length_m=args.upper_arm_length,
        body_mass_kg=args.body_mass,
        scaling=args.scaling,
        wrap_tolerance=None if args.wrap_tolerance == "off" else _wrap_tolerance(args.wrap_tolerance),
        equilibrium=args.equilibrium,
        wrap_floor=not args.no_wrap_floor,
    )
    axes = {name: parse_axis(name, getattr(args, name) or DEFAULT_AXES[name]) for name in ("ar", "pe", "se")}
    request = GenerationRequest(spec, axes["ar"], axes["pe"], axes["se"], parse_activations(args.activation))
    previous = signal.signal(signal.SIGTERM, _terminate)  # a cancelled job keeps its finished slices too
    try:
        sets = generate(request, args.out, workers=args.workers, progress=not args.quiet, scheduler=args.scheduler)
    except KeyboardInterrupt:
        ckpt = Checkpoint.path_for(Path(args.out))
        kept = f"finished slices kept in {ckpt}; run the same command again to resume" if ckpt.exists() else ""
        print(f"cuffguard: interrupted; {args.out} not written. {kept}", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    invalid = sum(s.n_invalid for s in sets)
    levels = ", ".join(f"{s.meta.activation:g}" for s in sets)
    print(f"wrote {args.out}: {sets[0].strain.shape[:3]} poses x {len(sets[0].tendons)} tendons, activation {levels};")
    print(f"  {invalid} invalid pose(s) (masked, listed in the metadata, unsafe in zones)")
    return 0


def cmd_maps_cohort(args: argparse.Namespace) -> int:
    from controller.biomech import DEFAULT_AXES, parse_activations
    from controller.biomech.cohort import CohortPatient, CohortResult, generate_cohort, read_patients
    from controller.biomech.grid import parse_axis

    patients = read_patients(args.patients)
    axes = [parse_axis(name, getattr(args, name) or DEFAULT_AXES[name]) for name in ("ar", "pe", "se")]
    where = args.scheduler or f"a local cluster of {args.workers} worker(s)"
    print(f"{len(patients)} patient(s) from {args.patients} -> {args.out}/<id>.npz, on {where}")

    def report(patient: CohortPatient, result: CohortResult) -> None:
        print(f"  {patient.id}: {'wrote' if result.computed else 'already done:'} {result.path}", flush=True)

    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        generate_cohort(
            patients, args.out, axes, parse_activations(args.activation), workers=args.workers,
            scheduler=args.scheduler, progress=not args.quiet, on_patient=report,
        )  # fmt: skip
    except KeyboardInterrupt:
        print("cuffguard: interrupted; finished patients kept; run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


def _names(text: str, n: int, flag: str) -> list[str]:
    names = [t.strip() for t in text.split(",")]
    if len(names) != n or not all(names):
        raise UsageError(f"{flag} {text!r}: expected {n} comma-separated names")
    return names


def _assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not sep or not name or number != number or abs(number) == float("inf"):
        raise UsageError(f"--set {text!r}: expected COORDINATE=VALUE (degrees, or m for a translation)")
    return name, number


def _groups(path: Path | None) -> dict[str, list[str]] | None:
    if path is None:
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UsageError(f"--groups {path}: not a readable JSON file: {exc}") from exc
    if not isinstance(data, dict):
        raise UsageError(f"--groups {path}: expected a JSON object tendon -> [muscle names]")
    return data


def _wrap_tolerance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.0 <= value < 1.0:
        raise UsageError(f"--wrap-tolerance {text!r}: expected a fraction of the radii in 0..1, or off")
    return value


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _load_for_compare(path: Path, activation: float | None) -> StrainMapSet:
    if path.is_dir():
        return StrainMapSet.from_baton(path)
    return StrainMapSet.load(path, activation)


def cmd_maps_compare(args: argparse.Namespace) -> int:
    from controller.biomech import compare_sets

    a = _load_for_compare(args.a, args.activation)
    b = _load_for_compare(args.b, args.activation)
    c = compare_sets(a, b, args.threshold)
    if args.json:
        print(json.dumps(c._asdict(), indent=2, default=lambda x: x._asdict()))
        return 0
    print(f"{args.a} vs {args.b}: {c.poses} shared valid poses; |difference| in % strain:")
    for t, d in c.per_tendon.items():
        print(f"  {t:14s} median {d.median:.3f}  p95 {d.p95:.3f}  max {d.max:.2f}")
    print(
        f"  zones at {c.threshold:g} % (max over tendons): IoU of unsafe grid points {c.unsafe_iou:.3f},"
        f" of points inside ellipses {c.zone_iou:.3f}"
    )
    print(f"  {args.b}'s unsafe grid points inside {args.a}'s zones: {c.coverage:.3f}")
    for tendon, pose, diff in c.worst:
        print(f"  largest: {tendon} at [AR, PE, SE] = {list(pose)} deg: {diff:+.2f} %")
    return 0


def cmd_maps_validate(args: argparse.Namespace) -> int:
    from controller.biomech.validate import run_validation

    return run_validation(args.reference, args.generic_model, args.workers, args.out)


def _add_grid_arguments(parser: argparse.ArgumentParser) -> None:
    """--ar, --pe, --se (START:STOP:STEP degrees) and --activation, for the commands that generate maps."""
    for name, default in (("ar", "-90:98:4"), ("pe", "-20:156:4"), ("se", "0:140:4")):
        parser.add_argument(f"--{name}", help=f"START:STOP:STEP in degrees, STOP inclusive (default {default})")
    parser.add_argument("--activation", default="0", help="muscle activation(s) A[,A...] in 0..1 (default 0)")
    # `--ar -90:90:4`: argparse takes values starting with "-" for options unless they look like negative
    # numbers; let START:STOP:STEP with a negative START count as one (argparse reads this attribute).
    parser._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.]+:[-\d.]+:[\d.]+$")


_SCHEDULER_HELP = (
    "a Dask scheduler's address (tls://host:8786 or tcp://host:8786) to run on that cluster instead of this machine"
)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from exc
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the `maps` group."""
    maps = sub.add_parser("maps", help="strain-map files")
    maps_sub = maps.add_subparsers(dest="maps_command", required=True, metavar="SUBCOMMAND")
    info = maps_sub.add_parser("info", help="grid, tendons, ranges and conditions of a map file")
    info.add_argument("file", type=Path)
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=cmd_maps_info)
    baton = maps_sub.add_parser("import-baton", help="import SS_0/IS_0/SuS_0/TM_0.npy (TU Delft BATON layout)")
    baton.add_argument("folder", type=Path)
    baton.add_argument("--out", type=Path, required=True, help="the cuffguard map file to write (.npz)")
    baton.set_defaults(func=cmd_maps_import_baton)

    gen = maps_sub.add_parser("generate", help="strain maps from an OpenSim model (Muscle.getTendonStrain, %%)")
    gen.add_argument("--model", required=True, help="built-in, or the path of an OpenSim .osim model")
    gen.add_argument("--out", type=Path, required=True, help="the map file to write (.npz)")
    _add_grid_arguments(gen)
    gen.add_argument(
        "--workers", type=_positive_int, default=1, help="processes (default 1; more: a local Dask cluster of them)"
    )
    gen.add_argument("--scheduler", help=_SCHEDULER_HELP)
    gen.add_argument("--upper-arm-length", type=finite_float, help="scale to this upper-arm length, m")
    gen.add_argument("--body-mass", type=finite_float, help="patient body mass, kg")
    gen.add_argument("--scaling", choices=("uniform", "humerus"), default="uniform", help="what the length scales")
    gen.add_argument(
        "--coordinates", default="axial_rot,plane_elv,shoulder_elv", help="the model's AR,PE,SE coordinate names"
    )
    gen.add_argument(
        "--set", action="append", default=[], metavar="COORD=VALUE", help="another coordinate's value (deg or m)"
    )
    gen.add_argument("--groups", type=Path, help="JSON {tendon: [muscle, ...]} (default: the shoulder model's)")
    gen.add_argument(
        "--combine",
        choices=COMBINE_METHODS,
        default=DEFAULT_COMBINE,
        help="a tendon's strain from its fascicles' (default %(default)s: the most strained fascicle, conservative)",
    )
    gen.add_argument("--wrap-tolerance", default="0.1", help="wrap check depth, fraction of the radii, or off")
    gen.add_argument(
        "--no-wrap-floor",
        action="store_true",
        help="take OpenSim's path as it is, even where it is shorter than without one of its closed wrap surfaces",
    )
    gen.add_argument(
        "--equilibrium",
        choices=EQUILIBRIUM_METHODS,
        default=DEFAULT_EQUILIBRIUM,
        help="the muscles' equilibrium: all poses of a map at once in numpy (default), or OpenSim's per pose",
    )
    gen.add_argument("--quiet", action="store_true", help="no progress bar")
    gen.set_defaults(func=cmd_maps_generate)

    coh = maps_sub.add_parser(
        "cohort",
        help="maps for many patients: the built-in model scaled to each row of a CSV, one DIR/<id>.npz each",
        description="PATIENTS.csv needs the columns id,upper_arm_length_m,body_mass_kg (m, kg; more may follow, an"
        " optional scaling column is used). Patients whose file already holds the same request are skipped, so a"
        " rerun resumes.",
    )
    coh.add_argument("patients", type=Path, help="the CSV of patients")
    coh.add_argument("--out", type=Path, required=True, help="the folder to write <id>.npz into (must exist)")
    _add_grid_arguments(coh)
    coh.add_argument("--workers", type=_positive_int, default=2, help="local cluster's processes (default 2)")
    coh.add_argument("--scheduler", help=_SCHEDULER_HELP)
    coh.add_argument("--quiet", action="store_true", help="no progress bars")
    coh.set_defaults(func=cmd_maps_cohort)

    cmp = maps_sub.add_parser("compare", help="per-tendon differences and zone overlap of two map files")
    cmp.add_argument("a", type=Path, help="a map file (or a BATON strain_maps folder)")
    cmp.add_argument("b", type=Path, help="a map file (or a BATON strain_maps folder)")
    cmp.add_argument("--threshold", type=finite_float, default=2.4, help="zone threshold in %% (default 2.4)")
    cmp.add_argument("--activation", type=finite_float, help="the level to compare in multi-activation files")
    cmp.add_argument("--json", action="store_true", help="print JSON")
    cmp.set_defaults(func=cmd_maps_compare)

    val = maps_sub.add_parser("validate", help="the slow validation against the BATON reference (figures for docs)")
    val.add_argument("--reference", type=Path, help="the BATON folder (default ../shared/reference/baton)")
    val.add_argument(
        "--generic-model",
        type=Path,
        help="the generic Thoracoscapular model (default ../shared/reference/tsm/ThoracoscapularShoulderModel.osim)",
    )
    val.add_argument("--workers", type=_positive_int, default=2)
    val.add_argument("--out", type=Path, default=Path("out/validate"), help="folder for the generated maps")
    val.set_defaults(func=cmd_maps_validate)
    _ = UsageError
