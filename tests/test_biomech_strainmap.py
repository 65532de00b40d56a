"""What generation needs from StrainMapSet, its file and zones: a validity mask (invalid poses are
unsafe), several activation levels in one file (format version 2), and version-1 files still loading."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from controller.errors import StrainMapError
from controller.maps import TENDONS, StrainMapMeta, StrainMapSet, save_levels
from controller.zones import compute_zones, unsafe_mask, zone_metrics

AR, PE, SE = np.arange(0.0, 12.0, 4.0), np.arange(0.0, 20.0, 4.0), np.arange(0.0, 16.0, 4.0)


def _set(activation: float = 0.0, valid: np.ndarray | None = None, strain: np.ndarray | None = None) -> StrainMapSet:
    shape = (len(AR), len(PE), len(SE), len(TENDONS))
    s = np.full(shape, 1.0) if strain is None else strain
    meta = StrainMapMeta(model="m", activation=activation, source="opensim", created="2024-01-01T00:00:00Z")
    return StrainMapSet(AR, PE, SE, TENDONS, s, meta, valid)


def test_invalid_poses_get_a_conservative_placeholder_and_count_as_unsafe() -> None:
    strain = np.full((3, 5, 4, 4), 1.0)
    strain[0, 0, 0] = 2.0
    strain[1, 2, 3] = np.nan
    valid = np.ones((3, 5, 4), dtype=bool)
    valid[1, 2, 3] = False
    maps = _set(strain=strain, valid=valid)
    assert maps.n_invalid == 1 and not maps.valid.flags.writeable
    assert np.array_equal(maps.strain[1, 2, 3], [2.0, 2.0, 2.0, 2.0])  # each tendon's max over valid poses
    mask = unsafe_mask(maps, 5.0)
    assert mask[1, 2, 3] and mask.sum() == 1
    assert unsafe_mask(maps, {"supraspinatus": 5.0})[1, 2, 3]
    zones = compute_zones(maps, 5.0)
    assert len(zones[1]) == 1 and zone_metrics(maps, zones).coverage == 1.0


def test_non_finite_strain_at_a_valid_pose_is_refused() -> None:
    strain = np.full((3, 5, 4, 4), 1.0)
    strain[1, 2, 3, 0] = np.nan
    with pytest.raises(StrainMapError, match="mark poses that could not be computed in `valid`"):
        _set(strain=strain)
    with pytest.raises(StrainMapError, match="valid has shape"):
        _set(valid=np.ones((3, 5), dtype=bool))


def test_levels_round_trip_in_one_version_2_file(tmp_path: Path) -> None:
    valid = np.ones((3, 5, 4), dtype=bool)
    valid[0, 1, 2] = False
    levels = [_set(0.0), _set(0.3, valid=valid)]
    save_levels(tmp_path / "m.npz", levels)
    back = StrainMapSet.load_levels(tmp_path / "m.npz")
    assert [b.meta.activation for b in back] == [0.0, 0.3]
    assert np.array_equal(back[1].valid, valid) and np.array_equal(back[1].strain, levels[1].strain)
    with pytest.raises(StrainMapError, match=r"choose one of activation \[0.0, 0.3\]"):
        StrainMapSet.load(tmp_path / "m.npz", activation=0.5)
    with pytest.raises(StrainMapError, match="distinct activations"):
        save_levels(tmp_path / "bad.npz", [_set(0.1), _set(0.1)])
    assert not (tmp_path / "bad.npz").exists()


def test_version_1_files_still_load(tmp_path: Path) -> None:
    maps = _set()
    header = {"format": "cuffguard-strainmap", "version": 1, "tendons": list(TENDONS)}
    header["meta"] = {k: v for k, v in maps.meta.model_dump().items() if k not in ("invalid_poses", "details")}
    members = {"ar": AR, "pe": PE, "se": SE, "strain": maps.strain, "header": np.array(json.dumps(header))}
    np.savez(tmp_path / "v1.npz", **members)
    loaded = StrainMapSet.load(tmp_path / "v1.npz")
    assert loaded.valid.all() and np.array_equal(loaded.strain, maps.strain)
    assert loaded.meta.created == "2024-01-01T00:00:00Z"
