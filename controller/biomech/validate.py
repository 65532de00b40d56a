"""Validation against the BATON reference maps (slow: two full-grid generations, ~1-2 min on 2 cores).

    cuffguard maps validate [--reference DIR] [--workers N] [--out DIR]
    python -m controller.biomech.validate

On the reference grid (AR -90..98, PE -20..156, SE 0..140, 4 deg; activation 0) it generates maps from
(1) the reference model (models/*.osim) and (2) the built-in model, and compares each with the reference
maps (strain_maps/): per tendon median / p95 / max |difference| in percent strain, and the zone IoU at
2.4 % on the max over tendons (unsafe grid points; invalid poses count as unsafe). It also reports the
same comparison with the wrap check off, the invalid-pose counts, and built-in vs reference model.
Needs ../shared/reference/baton (a developer's check; the product never needs it). Figures: docs/biomech.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from controller.biomech.compare import MapComparison, compare_sets
from controller.biomech.evaluator import BUILTIN, ModelSpec
from controller.biomech.generate import GenerationRequest, generate
from controller.biomech.grid import DEFAULT_AXES, parse_axis
from controller.errors import BiomechError
from controller.maps import StrainMapSet

DEFAULT_REFERENCE = Path(__file__).resolve().parents[3] / "shared" / "reference" / "baton"


def _print(label: str, c: MapComparison) -> None:
    print(f"\n{label}: {c.poses} poses valid in both")
    print("  tendon          median    p95     max   (|difference|, % strain)")
    for t, d in c.per_tendon.items():
        print(f"  {t:14s} {d.median:7.3f} {d.p95:7.3f} {d.max:7.2f}")
    print(f"  zone IoU at {c.threshold:g} %: unsafe grid points {c.unsafe_iou:.3f}, inside ellipses {c.zone_iou:.3f}")
    for tendon, pose, diff in c.worst[:3]:
        print(f"  largest: {tendon} at [AR, PE, SE] = {list(pose)} deg: {diff:+.2f} %")


def run_validation(reference: Path | None, workers: int, out: Path) -> int:
    """Generate, compare and print (see the module docstring). Returns 0."""
    reference = reference or DEFAULT_REFERENCE
    models = sorted((reference / "models").glob("*.osim"))
    if not models or not (reference / "strain_maps").is_dir():
        raise BiomechError(f"no BATON reference at {reference} (models/*.osim and strain_maps/ expected)")
    ref_maps = StrainMapSet.from_baton(reference / "strain_maps")
    out.mkdir(parents=True, exist_ok=True)
    ar, pe, se = (parse_axis(n, DEFAULT_AXES[n]) for n in ("ar", "pe", "se"))
    results: dict[str, StrainMapSet] = {}
    runs = (
        ("reference model", ModelSpec(model=str(models[0]))),
        ("built-in model", ModelSpec(model=BUILTIN)),
        ("reference model, wrap check off", ModelSpec(model=str(models[0]), wrap_tolerance=None)),
    )
    for label, spec in runs:
        t0 = time.perf_counter()
        target = out / (label.replace(" ", "-").replace(",", "") + ".npz")
        results[label] = generate(GenerationRequest(spec, ar, pe, se), target, workers=workers)[0]
        s = results[label]
        print(f"{label}: {s.valid.size} poses in {time.perf_counter() - t0:.1f} s with {workers} worker(s);")
        counts = s.meta.details.get("invalid_counts", {})
        print(f"  invalid {s.n_invalid} ({100 * s.n_invalid / s.valid.size:.1f} %): {counts}")
    for label, maps in results.items():
        _print(f"{label} vs reference maps", compare_sets(maps, ref_maps))
    _print(
        "built-in vs reference model (both generated here)",
        compare_sets(results["built-in model"], results["reference model"]),
    )
    return 0


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m controller.biomech.validate", description=__doc__.split("\n")[0])
    parser.add_argument("--reference", type=Path, default=None)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/validate"))
    args = parser.parse_args()
    raise SystemExit(run_validation(args.reference, args.workers, args.out))


if __name__ == "__main__":
    main()
