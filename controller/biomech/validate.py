"""Validation against the BATON reference maps (slow: three full-grid generations, ~2 min on 2 cores).

    cuffguard maps validate [--reference DIR] [--generic-model OSIM] [--workers N] [--out DIR]
    python -m controller.biomech.validate

On the reference grid (AR -90..98, PE -20..156, SE 0..140, 4 deg; activation 0) it generates maps from
(1) the built-in model (the product's default: each tendon the maximum over its fascicles, wrap check on),
(2) the generic Thoracoscapular model the built-in one is derived from (its .osim; they must agree), and
(3) the built-in model with the mean over fascicles, and compares each with the reference maps
(strain_maps/): per tendon median / p95 / max |difference| in percent strain, the zone IoU at 2.4 % on the
max over tendons (unsafe grid points, and grid points inside the fitted ellipses; invalid poses count as
unsafe), and the share of the reference's unsafe grid points our zones enclose. It prints the targets of
the built-in model and whether each is met. Needs ../shared/reference/baton and ../shared/reference/tsm
(a developer's check; the product never needs them). Figures: docs/biomech.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import NamedTuple

from controller.biomech.compare import MapComparison, compare_sets
from controller.biomech.evaluator import BUILTIN, ModelSpec
from controller.biomech.generation import GenerationRequest, generate
from controller.biomech.grid import DEFAULT_AXES, parse_axis
from controller.biomech.tendon_groups import TendonGroups
from controller.errors import BiomechError
from controller.maps import StrainMapSet

_SHARED_REFERENCE = Path(__file__).resolve().parents[3] / "shared" / "reference"
DEFAULT_REFERENCE = _SHARED_REFERENCE / "baton"
DEFAULT_GENERIC_MODEL = _SHARED_REFERENCE / "tsm" / "ThoracoscapularShoulderModel.osim"


class Targets(NamedTuple):
    """What the built-in model must reach against the reference maps (issue 10)."""

    median_abs_difference: float = 0.05  # % strain, every tendon
    unsafe_iou: float = 0.85  # grid points above 2.4 %
    zone_iou: float = 0.90  # grid points inside the ellipses
    coverage: float = 0.97  # share of the reference's unsafe grid points inside our zones

    def verdicts(self, c: MapComparison) -> list[tuple[str, bool]]:
        """(what, met) per target."""
        worst = max(d.median for d in c.per_tendon.values())
        return [
            (
                f"median |difference| <= {self.median_abs_difference} for every tendon (worst {worst:.3f})",
                worst <= self.median_abs_difference,
            ),
            (f"zone IoU (grid points) >= {self.unsafe_iou} ({c.unsafe_iou:.3f})", c.unsafe_iou >= self.unsafe_iou),
            (f"zone IoU (ellipses) >= {self.zone_iou} ({c.zone_iou:.3f})", c.zone_iou >= self.zone_iou),
            (
                f"reference's unsafe points inside our zones >= {self.coverage} ({c.coverage:.3f})",
                c.coverage >= self.coverage,
            ),
        ]


def _print(label: str, c: MapComparison) -> None:
    print(f"\n{label}: {c.poses} poses valid in both")
    print("  tendon          median    p95     max   (|difference|, % strain)")
    for t, d in c.per_tendon.items():
        print(f"  {t:14s} {d.median:7.3f} {d.p95:7.3f} {d.max:7.2f}")
    print(f"  zone IoU at {c.threshold:g} %: unsafe grid points {c.unsafe_iou:.3f}, inside ellipses {c.zone_iou:.3f}")
    print(f"  the reference's unsafe grid points inside these zones: {c.coverage:.3f}")
    for tendon, pose, diff in c.worst[:3]:
        print(f"  largest: {tendon} at [AR, PE, SE] = {list(pose)} deg: {diff:+.2f} %")


def run_validation(reference: Path | None, generic_model: Path | None, workers: int, out: Path) -> int:
    """Generate, compare and print (see the module docstring). Returns 0."""
    reference = reference or DEFAULT_REFERENCE
    generic_model = generic_model or DEFAULT_GENERIC_MODEL
    if not (reference / "strain_maps").is_dir():
        raise BiomechError(f"no BATON reference maps at {reference / 'strain_maps'}")
    if not generic_model.is_file():
        raise BiomechError(f"no generic Thoracoscapular model at {generic_model} (--generic-model)")
    ref_maps = StrainMapSet.from_baton(reference / "strain_maps")
    out.mkdir(parents=True, exist_ok=True)
    ar, pe, se = (parse_axis(n, DEFAULT_AXES[n]) for n in ("ar", "pe", "se"))
    results: dict[str, StrainMapSet] = {}
    runs = (
        ("built-in model", ModelSpec(model=BUILTIN)),
        ("generic model (.osim)", ModelSpec(model=str(generic_model))),
        ("built-in model, mean over fascicles", ModelSpec(model=BUILTIN, groups=TendonGroups.create(combine="mean"))),
    )
    for label, spec in runs:
        t0 = time.perf_counter()
        target = out / (label.replace(" ", "-").replace(",", "").replace("(", "").replace(")", "") + ".npz")
        results[label] = generate(GenerationRequest(spec, ar, pe, se), target, workers=workers)[0]
        s = results[label]
        print(f"{label}: {s.valid.size} poses in {time.perf_counter() - t0:.1f} s with {workers} worker(s);")
        counts = s.meta.details.get("invalid_counts", {})
        print(f"  invalid {s.n_invalid} ({100 * s.n_invalid / s.valid.size:.2f} %): {counts}")
    comparisons = {label: compare_sets(maps, ref_maps) for label, maps in results.items()}
    for label, c in comparisons.items():
        _print(f"{label} vs reference maps", c)
    _print(
        "built-in vs generic model (both generated here)",
        compare_sets(results["built-in model"], results["generic model (.osim)"]),
    )
    print("\ntargets, built-in model vs reference maps:")
    for what, met in Targets().verdicts(comparisons["built-in model"]):
        print(f"  {'met    ' if met else 'NOT MET'} {what}")
    return 0


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m controller.biomech.validate", description=__doc__.split("\n")[0])
    parser.add_argument("--reference", type=Path, default=None, help=f"BATON folder (default {DEFAULT_REFERENCE})")
    parser.add_argument("--generic-model", type=Path, default=None, help=f"default {DEFAULT_GENERIC_MODEL}")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/validate"))
    args = parser.parse_args()
    raise SystemExit(run_validation(args.reference, args.generic_model, args.workers, args.out))


if __name__ == "__main__":
    main()
