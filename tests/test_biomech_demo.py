"""The shipped demo maps are what the CLI computes from the built-in model for the demo patient."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from app.cli import main
from controller.maps import StrainMapSet
from controller.zones import unsafe_mask

DEMO = Path(__file__).resolve().parents[1] / "profiles" / "demo"


def test_the_cli_reproduces_part_of_the_shipped_demo_maps(tmp_path: Path) -> None:
    patient = json.loads((DEMO / "patient.json").read_text())
    shipped = StrainMapSet.load(DEMO / "strainmaps.npz")
    out = tmp_path / "part.npz"
    argv = ["maps", "generate", "--model", "built-in", "--out", str(out), "--quiet"]
    argv += ["--ar", "-90:-86:4", "--pe", "-20:16:4", "--se", "0:40:4"]
    argv += ["--upper-arm-length", str(patient["upper_arm_length_m"]), "--body-mass", str(patient["body_mass_kg"])]
    assert main(argv) == 0
    part = StrainMapSet.load(out)
    sub = np.ix_(range(2), range(10), range(11))
    assert np.array_equal(part.valid, shipped.valid[sub])
    valid = part.valid[..., None] & np.ones(4, dtype=bool)  # invalid poses hold each set's own placeholder
    assert np.allclose(part.strain[valid], shipped.strain[sub][valid], atol=1e-9)
    assert shipped.meta.details["scaling"] == "uniform" and shipped.meta.details["body_mass_kg"] == 75.0


def test_demo_maps_are_plausible_and_their_invalid_poses_are_listed() -> None:
    maps = StrainMapSet.load(DEMO / "strainmaps.npz")
    assert len(maps.meta.invalid_poses) == maps.n_invalid < 0.01 * maps.valid.size
    unsafe = unsafe_mask(maps, 2.4)
    assert 0.02 < unsafe.mean() < 0.3  # measured 6.6 % (docs/biomech.md)
    assert np.all(unsafe[~maps.valid])
