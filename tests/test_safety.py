"""The safe reference: outside every zone on a map, inside the range of motion, interpolated in AR,
continuous across maps, keeping the side a zone was entered from, and the nearest safe point where zones
overlap."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.errors import KinematicsError, ZoneError
from controller.maps import StrainMapSet
from controller.safety import RangeOfMotion, SafetyField
from controller.zones import Ellipse, ZoneSet, compute_zones

AR = np.array([-4.0, 0.0, 4.0, 8.0])
PE = np.arange(-20.0, 157.0, 4.0)
SE = np.arange(0.0, 141.0, 4.0)


def zone_set(per_map: list[list[Ellipse]]) -> ZoneSet:
    return ZoneSet(ar=AR[: len(per_map)], pe=PE, se=SE, threshold=2.4, method="mvee", zones=tuple(map(tuple, per_map)))


def circle(pe: float, se: float, r: float) -> Ellipse:
    return Ellipse.from_axes([pe, se], r, r, 0.0)


def nearest_safe_brute_force(ellipses: list[Ellipse], rom: RangeOfMotion, p: np.ndarray) -> float:
    """Distance from p to the safe set, by dense sampling of its boundary."""
    pts = [e.boundary(np.linspace(0, 2 * math.pi, 40000, endpoint=False)) * 1.0 + 0.0 for e in ellipses]
    t = np.linspace(0, 1, 20000)
    (pl, ph), (sl, sh) = rom.pe, rom.se
    edges = [np.stack([pl + (ph - pl) * t, np.full_like(t, s)], 1) for s in (sl, sh)]
    edges += [np.stack([np.full_like(t, q), sl + (sh - sl) * t], 1) for q in (pl, ph)]
    P = np.concatenate(pts + edges)
    inside = np.zeros(len(P), dtype=bool)
    for e in ellipses:
        d = P - e.center
        inside |= np.einsum("ni,ij,nj->n", d, e.A, d) < 1.0 - 1e-9
    inbox = (P[:, 0] >= pl) & (P[:, 0] <= ph) & (P[:, 1] >= sl) & (P[:, 1] <= sh)
    P = P[~inside & inbox]
    return float(np.min(np.hypot(*(P - p).T)))


def test_safe_pose_is_its_own_reference() -> None:
    field = SafetyField(zone_set([[circle(60, 60, 10)], [circle(60, 60, 10)]]))
    r = field.reference([-2.0, 20.0, 30.0])
    assert np.array_equal(r.alpha, [-2.0, 20.0, 30.0])
    assert not r.unsafe and not r.outside_rom


def test_reference_is_the_closest_boundary_point_and_interpolates_in_ar() -> None:
    field = SafetyField(zone_set([[circle(60, 60, 10)], []]))
    on_map = field.reference([-4.0, 64.0, 60.0])
    assert on_map.unsafe
    assert np.allclose(on_map.alpha, [-4.0, 70.0, 60.0])
    between = field.reference([-3.0, 64.0, 60.0])  # weight 0.25 on the safe map at AR 0
    assert np.allclose(between.alpha, [-3.0, 0.75 * 70.0 + 0.25 * 64.0, 60.0])
    assert between.maps[0].unsafe and not between.maps[1].unsafe
    assert between.maps[1].weight == pytest.approx(0.25)


def test_ar_beyond_the_grid_uses_the_end_map() -> None:
    field = SafetyField(zone_set([[], [circle(60, 60, 10)]]), rom=RangeOfMotion(ar=(-90.0, 90.0)))
    r = field.reference([30.0, 64.0, 60.0])
    assert r.maps[1].index == 1 and r.maps[1].weight == 1.0
    assert np.allclose(r.alpha, [30.0, 70.0, 60.0])


def test_overlapping_zones_reference_is_outside_all_and_nearest() -> None:
    zones = [circle(60, 60, 10), circle(72, 60, 10), Ellipse.from_axes([66, 70], 14, 4, 0.3)]
    field = SafetyField(zone_set([zones, zones]), hysteresis=False)  # memory would keep a side
    rng = np.random.default_rng(3)
    for _ in range(60):
        p = rng.uniform([48, 48], [84, 76])
        if not any(e.contains(p) for e in zones):
            continue
        r = field.reference([-4.0, *p])
        q = r.alpha[1:]
        assert not any(e.contains(q) for e in zones)
        assert np.hypot(*(q - p)) <= nearest_safe_brute_force(zones, field.rom, p) + 2e-3


def test_reference_stays_in_the_range_of_motion() -> None:
    rom = RangeOfMotion(ar=(-4.0, 8.0), pe=(0.0, 120.0), se=(10.0, 120.0))
    zones = [Ellipse.from_axes([5.0, 60.0], 20.0, 60.0, 0.0)]  # reaches past PE 0 and both SE limits
    field = SafetyField(zone_set([zones, zones]), rom=rom, hysteresis=False)
    for p in ([1.0, 60.0], [10.0, 15.0], [20.0, 100.0], [-10.0, 60.0], [50.0, 130.0]):
        r = field.reference([-4.0, *p])
        q = r.alpha[1:]
        assert 0.0 <= q[0] <= 120.0 and 10.0 <= q[1] <= 120.0
        assert not zones[0].contains(q)
        assert np.hypot(*(q - p)) <= nearest_safe_brute_force(zones, rom, np.array(p)) + 2e-3
    outside = field.reference([20.0, 60.0, 60.0])
    assert outside.outside_rom and outside.unsafe and outside.alpha[0] == 8.0


def test_keeps_the_side_the_zone_was_entered_from() -> None:
    zones = [Ellipse.from_axes([60.0, 60.0], 30.0, 8.0, 0.0)]  # medial axis: SE = 60 for |PE - 60| < 27.9
    path = [[-4.0, 60.0, se] for se in np.linspace(70.0, 58.0, 200)]  # enters from above, crosses the axis
    tracked = SafetyField(zone_set([zones, zones]))
    refs = np.array([tracked.reference(a).alpha for a in path])
    assert np.all(refs[1:, 2] > 60.0)  # still guided back up, the way the patient came
    assert np.max(np.abs(np.diff(refs, axis=0))) < 0.5
    memoryless = SafetyField(zone_set([zones, zones]), hysteresis=False)
    jumps = np.abs(np.diff([memoryless.reference(a).alpha for a in path], axis=0))
    assert np.max(jumps) > 10.0  # the thesis's projection jumps across the medial axis
    tracked.reset()
    assert tracked.reference(path[-1]).alpha[2] < 60.0  # without memory: the nearest side


def test_side_switches_once_past_the_band_and_does_not_chatter() -> None:
    zones = [Ellipse.from_axes([60.0, 60.0], 30.0, 8.0, 0.0)]
    field = SafetyField(zone_set([zones, zones]))
    down = np.linspace(70.0, 54.0, 300)  # past 2/3 of the way across: the side is given up
    wobble = 56.0 + 2.5 * np.sin(np.linspace(0, 6 * np.pi, 300))  # wavering around the switch point
    refs = np.array([field.reference([-4.0, 60.0, se]).alpha[2] for se in np.concatenate([down, wobble])])
    switches = np.flatnonzero(np.abs(np.diff(refs)) > 5.0)
    assert len(switches) == 1  # one switch, no chattering afterwards
    assert 56.0 < down[switches[0]] < 58.0  # where the top is twice as far as the bottom (57.33 deg)
    assert np.all(refs[switches[0] + 1 :] < 60.0)


def test_reference_is_continuous_across_maps() -> None:
    zones = zone_set([[circle(60, 60, 10)], [circle(64, 62, 12)], [circle(70, 60, 8)], []])
    field = SafetyField(zones)
    ars = np.linspace(-4.0, 8.0, 1201)
    refs = np.array([field.reference([a, 62.0, 61.0]).alpha for a in ars])
    steps = np.abs(np.diff(refs[:, 1:], axis=0))
    assert np.max(steps) < 0.2  # 0.01 deg of AR never moves the reference more than 0.2 deg


def test_no_safe_pose_left_is_refused() -> None:
    with pytest.raises(ZoneError, match="no safe pose"):
        SafetyField(zone_set([[circle(70, 70, 200)], []]))


@pytest.mark.parametrize("alpha", [[0.0, float("nan"), 10.0], [0.0, 1.0], "abc", [0.0, 1.0, float("inf")]])
def test_bad_alpha_is_rejected(alpha: object) -> None:
    field = SafetyField(zone_set([[], []]))
    with pytest.raises(KinematicsError):
        field.reference(alpha)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def reference_field(baton_maps: StrainMapSet) -> SafetyField:
    return SafetyField(compute_zones(baton_maps, 2.4), hysteresis=False)


@settings(max_examples=400, deadline=None)
@given(st.integers(0, 45), st.floats(-20.0, 160.0), st.floats(0.0, 144.0))
def test_reference_maps_on_a_map_the_reference_is_outside_every_zone(
    reference_field: SafetyField, i: int, pe: float, se: float
) -> None:
    ar = float(reference_field.zones.ar[i])  # -90..90: within the range of motion
    r = reference_field.reference([ar, pe, se])
    q = r.alpha[1:]
    assert r.alpha[0] == ar
    assert not any(e.contains(q) for e in reference_field.zones[i])
    assert -20.0 <= q[0] <= 160.0 and 0.0 <= q[1] <= 144.0
    assert r.unsafe == any(e.contains([pe, se]) for e in reference_field.zones[i])


@settings(max_examples=300, deadline=None)
@given(st.floats(-90.0, 90.0), st.floats(-20.0, 160.0), st.floats(0.0, 144.0))
def test_reference_maps_every_reference_is_finite_and_in_range(
    reference_field: SafetyField, ar: float, pe: float, se: float
) -> None:
    r = reference_field.reference([ar, pe, se])
    assert np.all(np.isfinite(r.alpha))
    assert -20.0 <= r.alpha[1] <= 160.0 and 0.0 <= r.alpha[2] <= 144.0
    if not r.unsafe:
        assert np.array_equal(r.alpha, [ar, pe, se])
