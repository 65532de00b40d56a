"""Unsafe zones: every unsafe grid cell is enclosed, clustering joins diagonal neighbours, per-tendon
thresholds, the tight option, JSON round trips, and the figures on the reference maps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from controller.errors import ZoneError
from controller.maps import TENDONS, StrainMapMeta, StrainMapSet
from controller.zones import ZoneSet, compute_zones, unsafe_mask, zone_metrics

REPO = Path(__file__).resolve().parents[1]


def grid_maps(unsafe: dict[int, list[tuple[int, int]]], n_ar: int = 3, tendon: int = 0) -> StrainMapSet:
    """Maps on AR 0, 4, 8..., PE and SE 0..76 (4 deg): strain 1 %, 5 % at the given (i_pe, i_se) cells."""
    strain = np.ones((n_ar, 20, 20, 4))
    for i, cells in unsafe.items():
        for ipe, ise in cells:
            strain[i, ipe, ise, tendon] = 5.0
    return StrainMapSet(
        np.arange(n_ar) * 4.0, np.arange(20) * 4.0, np.arange(20) * 4.0, TENDONS, strain,
        StrainMapMeta(model="test grid", activation=0.0, speed=0.0, load=0.0, source="test"),
    )  # fmt: skip


def all_unsafe_points_covered(maps: StrainMapSet, zones: ZoneSet, threshold: float = 2.4) -> bool:
    mask = unsafe_mask(maps, threshold)
    for i in range(len(maps.ar)):
        for ipe, ise in np.argwhere(mask[i]):
            p = [maps.pe[ipe], maps.se[ise]]
            if not any(e.contains(p) for e in zones[i]):
                return False
    return True


def test_single_point_and_line_give_real_ellipses_enclosing_their_cells() -> None:
    maps = grid_maps({0: [(5, 5)], 1: [(2, k) for k in range(3, 12)]})
    zones = compute_zones(maps, 2.4)
    assert [len(z) for z in zones] == [1, 1, 0]
    (point,) = zones[0]
    assert point.contains([20.0, 20.0])
    for corner in ([18.0, 18.0], [22.0, 22.0], [18.0, 22.0], [22.0, 18.0]):
        assert point.value(corner) <= 1.0 + 1e-9  # the cell's corners are enclosed
    (line,) = zones[1]
    b = min(line.semi_axes)
    assert b >= 2.0 - 1e-9  # a line of cells is a real ellipse, at least a cell wide
    assert all_unsafe_points_covered(maps, zones)


def test_diagonal_neighbours_join_and_two_steps_apart_do_not() -> None:
    maps = grid_maps({0: [(5, 5), (6, 6), (7, 7)], 1: [(5, 5), (7, 5)]})
    zones = compute_zones(maps, 2.4)
    assert len(zones[0]) == 1
    assert len(zones[1]) == 2


def test_per_tendon_threshold() -> None:
    maps = grid_maps({0: [(5, 5)]}, tendon=2)  # subscapularis high at one cell
    assert len(compute_zones(maps, {"subscapularis": 2.4})[0]) == 1
    assert len(compute_zones(maps, {"supraspinatus": 2.4})[0]) == 0
    assert len(compute_zones(maps, {"subscapularis": 6.0, "supraspinatus": 0.5})[0]) == 1  # 1 % > 0.5 % everywhere
    with pytest.raises(ZoneError, match="unknown tendons"):
        compute_zones(maps, {"deltoid": 2.4})


@pytest.mark.parametrize("bad", [float("nan"), -1.0, float("inf"), "2.4", True])
def test_invalid_thresholds_are_rejected(bad: object) -> None:
    with pytest.raises(ZoneError, match="threshold"):
        compute_zones(grid_maps({}), bad)  # type: ignore[arg-type]


def test_unknown_method_is_rejected() -> None:
    with pytest.raises(ZoneError, match="available"):
        compute_zones(grid_maps({}), 2.4, method="hull")


def test_json_round_trip_is_exact(tmp_path: Path) -> None:
    maps = grid_maps({0: [(5, 5), (6, 6)], 2: [(1, 1), (15, 15)]})
    zones = compute_zones(maps, {"supraspinatus": 2.4})
    back = ZoneSet.from_json(zones.to_json())
    assert back.threshold == zones.threshold and back.method == zones.method
    for a, b in zip(zones, back, strict=True):
        assert [e.to_dict() for e in a] == [e.to_dict() for e in b]
    zones.save(tmp_path / "z.json")
    assert ZoneSet.load(tmp_path / "z.json").to_json() == zones.to_json()
    assert [p.name for p in tmp_path.iterdir()] == ["z.json"]  # no temp file left behind


def test_malformed_zone_files_give_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ZoneError, match="not valid JSON"):
        ZoneSet.from_json("{")
    with pytest.raises(ZoneError, match="not a cuffguard zone set"):
        ZoneSet.from_json(json.dumps({"format": "other"}))
    data = compute_zones(grid_maps({0: [(5, 5)]}), 2.4).to_dict()
    data["version"] = 99
    with pytest.raises(ZoneError, match="version"):
        ZoneSet.from_dict(data)
    with pytest.raises(ZoneError, match="cannot read"):
        ZoneSet.load(tmp_path / "missing.json")


@pytest.mark.parametrize("method", ["mvee", "tight"])
def test_reference_maps_every_unsafe_point_is_inside_a_zone(baton_maps: StrainMapSet, method: str) -> None:
    zones = compute_zones(baton_maps, 2.4, method=method)
    metrics = zone_metrics(baton_maps, zones)
    assert metrics.unsafe_covered == metrics.unsafe_points
    assert all_unsafe_points_covered(baton_maps, zones)
    assert 0.17 < metrics.unsafe_points / (metrics.unsafe_points + metrics.safe_points) < 0.21  # ~19 % (README)


def test_tight_zones_are_less_conservative_on_the_reference_maps(baton_maps: StrainMapSet) -> None:
    loose = zone_metrics(baton_maps, compute_zones(baton_maps, 2.4, method="mvee"))
    tight = zone_metrics(baton_maps, compute_zones(baton_maps, 2.4, method="tight"))
    tighter = zone_metrics(baton_maps, compute_zones(baton_maps, 2.4, method="tight", max_excess=0.25))
    for m in (tight, tighter):
        assert m.unsafe_covered == m.unsafe_points
    assert tight.safe_inside < 0.6 * loose.safe_inside  # measured 4584 vs 8342
    assert tighter.safe_inside < 0.35 * loose.safe_inside  # measured 2307


def test_demo_maps_zones_cover_all_unsafe_points() -> None:
    maps = StrainMapSet.load(REPO / "profiles" / "demo" / "strainmaps.npz")
    for method in ("mvee", "tight"):
        zones = compute_zones(maps, 2.4, method=method)
        assert zone_metrics(maps, zones).coverage == 1.0
