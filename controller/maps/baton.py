"""Import of the BATON reference maps (TU Delft; shared/reference/baton/README.md).

The layout: one .npy per tendon (SS_0, IS_0, SuS_0, TM_0), each (48, 45, 36) [AR][PE][SE] in percent, on the
grid AR -90..98, PE -20..156, SE 0..140 degrees, 4-degree steps. `read_baton` returns the arrays; the set is
built by StrainMapSet.from_baton.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from controller.errors import StrainMapError
from controller.maps.tendons import Tendon

# file stem -> tendon
BATON_FILES: dict[str, Tendon] = {
    "SS_0": "supraspinatus",
    "IS_0": "infraspinatus",
    "SuS_0": "subscapularis",
    "TM_0": "teres_minor",
}
BATON_MODEL = "baton right_arm_GH_full_scaled_preservingMass_muscles"
BATON_AXES = (np.arange(-90, 102, 4.0), np.arange(-20, 160, 4.0), np.arange(0, 144, 4.0))  # AR, PE, SE (deg)


def read_baton(folder: str | os.PathLike[str]) -> tuple[tuple[Tendon, ...], np.ndarray]:
    """(tendons, strain (48, 45, 36, 4) in percent) from the BATON files in folder (the strain_maps/ folder);
    StrainMapError naming the missing or malformed file."""
    folder = Path(folder)
    missing = [f"{stem}.npy" for stem in BATON_FILES if not (folder / f"{stem}.npy").is_file()]
    if missing:
        raise StrainMapError(
            f"BATON strain maps missing in {folder}: {missing};"
            f" expected {[s + '.npy' for s in BATON_FILES]} (the strain_maps/ folder)"
        )
    shape = tuple(a.size for a in BATON_AXES)
    maps = []
    for stem in BATON_FILES:
        try:
            m = np.load(folder / f"{stem}.npy", allow_pickle=False)
        except (OSError, ValueError, EOFError) as e:
            raise StrainMapError(f"{folder / stem}.npy is not a readable .npy array: {e}") from e
        if m.shape != shape:
            raise StrainMapError(f"{stem}.npy has shape {m.shape}, expected {shape} [AR][PE][SE]")
        maps.append(m)
    return tuple(BATON_FILES.values()), np.stack(maps, axis=-1)
