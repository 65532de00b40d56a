"""StrainMapSet: validation, interpolation, the file format (round trip, atomicity, clear errors),
the BATON import and the shipped demo maps."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from datetime import UTC
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import controller.maps.file as strainmap_file
from controller.errors import StrainMapError
from controller.maps import TENDONS, StrainMapMeta, StrainMapSet
from controller.strain_limits import MAP_STRAIN_PERCENT

DEMO = Path(__file__).resolve().parents[1] / "profiles" / "demo"
META = StrainMapMeta(model="test", activation=0.0, source="test", created="2024-01-01T00:00:00Z")
AR, PE, SE = np.linspace(-7.3, 11.1, 5), np.arange(4) * 2.5, np.arange(6) * 3.3 - 1.0


def small_set(**changes: Any) -> StrainMapSet:
    """A 5 x 4 x 6 x 3 set with irregular-looking (but uniform) axes and strain of both signs."""
    kwargs: dict[str, Any] = {"ar": AR, "pe": PE, "se": SE, "tendons": TENDONS[:3], "meta": META}
    kwargs["strain"] = np.random.default_rng(1).normal(scale=5.0, size=(5, 4, 6, 3))
    kwargs.update(changes)
    return StrainMapSet(**kwargs)


def assert_same(a: StrainMapSet, b: StrainMapSet) -> None:
    for name in ("ar", "pe", "se", "strain"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype == np.float64 and x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert a.tendons == b.tendons and a.meta == b.meta


@st.composite
def strain_sets(draw: st.DrawFn) -> StrainMapSet:
    axes = []
    for _ in range(3):
        n, start = draw(st.integers(2, 4)), draw(st.integers(-90, 90))
        axes.append(start + draw(st.floats(0.1, 10.0)) * np.arange(n))
    tendons = draw(st.permutations(TENDONS))[: draw(st.integers(1, 4))]
    physical = st.floats(*MAP_STRAIN_PERCENT)  # every finite value a set may hold
    strain = draw(arrays(np.float64, (*(a.size for a in axes), len(tendons)), elements=physical))
    created = draw(st.datetimes(timezones=st.just(UTC))).isoformat()
    meta = StrainMapMeta(
        model=draw(st.text(min_size=1)),
        activation=draw(st.floats(0.0, 1.0)),
        speed=draw(st.floats(0.0, 1e3)),
        load=draw(st.floats(0.0, 1e3)),
        source=draw(st.sampled_from(["synthetic", "baton", "opensim"])),
        created=created,
    )
    return StrainMapSet(*axes, tendons, strain, meta)


# --- the file format --------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(strain_sets())
def test_save_load_round_trip_is_exact(maps: StrainMapSet) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "maps.npz"
        maps.save(path)
        assert_same(StrainMapSet.load(path), maps)
        with np.load(path, allow_pickle=False) as npz:
            header = json.loads(str(npz["header"][()]))
        assert (header["format"], header["version"]) == ("cuffguard-strainmap", 2)
        assert os.listdir(d) == ["maps.npz"]


@pytest.mark.parametrize("fail_at", ["write", "replace"])
def test_failed_save_leaves_the_old_file_intact_and_no_temp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fail_at: str
) -> None:
    path = tmp_path / "maps.npz"
    old = small_set()
    old.save(path)

    def half_write(f: Any, *args: Any, **kwargs: Any) -> None:
        f.write(b"PK\x03\x04 partial")
        raise OSError("disk full")

    def refuse(*args: Any) -> None:
        raise OSError("rename refused")

    if fail_at == "write":
        monkeypatch.setattr(strainmap_file.np, "savez_compressed", half_write)
    else:
        monkeypatch.setattr(strainmap_file.os, "replace", refuse)
    with pytest.raises(OSError):
        small_set(meta=META.model_copy(update={"activation": 0.5})).save(path)
    monkeypatch.undo()
    assert os.listdir(tmp_path) == ["maps.npz"]
    assert_same(StrainMapSet.load(path), old)


def _write_npz(path: Path, header: dict[str, Any] | None, **members: Any) -> None:
    if header is not None:
        members["header"] = np.array(json.dumps(header))
    np.savez(path, **members)


def test_load_gives_clear_errors_for_missing_foreign_newer_and_corrupt_files(tmp_path: Path) -> None:
    good = tmp_path / "good.npz"
    small_set().save(good)
    arrays_ = {k: getattr(small_set(), k) for k in ("ar", "pe", "se", "strain")}
    header = {"format": "cuffguard-strainmap", "version": 1, "tendons": list(TENDONS[:3])}
    header["meta"] = META.model_dump()
    np.save(tmp_path / "bare.npy", np.zeros(3))
    (tmp_path / "text.npz").write_text("not a zip at all")
    _write_npz(tmp_path / "noheader.npz", None, **arrays_)
    _write_npz(tmp_path / "foreign.npz", {**header, "format": "something-else"}, **arrays_)
    _write_npz(tmp_path / "newer.npz", {**header, "version": 3}, **arrays_)
    _write_npz(tmp_path / "nostrain.npz", header, ar=AR, pe=PE, se=SE)
    _write_npz(tmp_path / "badmeta.npz", {**header, "meta": {"model": "x"}}, **arrays_)
    data = good.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(data[: len(data) // 2])
    flipped = bytearray(data)
    flipped[len(data) // 3 : len(data) // 3 + 64] = bytes(64)
    (tmp_path / "flipped.npz").write_bytes(bytes(flipped))
    cases = {
        "absent.npz": "no strain-map file",
        "bare.npy": "bare .npy",
        "text.npz": "not a cuffguard strain-map file",
        "noheader.npz": "no header",
        "foreign.npz": "format is not",
        "newer.npz": "newer than this cuffguard reads",
        "nostrain.npz": "corrupt",
        "badmeta.npz": "invalid strain-map metadata",
        "truncated.npz": "strain-map file",
        "flipped.npz": "corrupt",
    }
    for name, message in cases.items():
        with pytest.raises(StrainMapError, match=message):
            StrainMapSet.load(tmp_path / name)


# --- validation -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"pe": [0.0, 4.0, 8.0, 13.0]}, r"pe is not uniform: steps range 4\.\.5 deg"),
        ({"ar": AR[::-1]}, "ar is not strictly increasing"),
        ({"se": [1.0]}, "at least 2 points"),
        ({"strain": np.zeros((5, 4, 6, 4))}, r"strain has shape \(5, 4, 6, 4\) but .* give \(5, 4, 6, 3\)"),
        ({"strain": np.full((5, 4, 6, 3), np.nan)}, "360 non-finite values, first at ar=-7.3, pe=0, se=-1"),
        (
            {"strain": np.full((5, 4, 6, 3), -1e308)},
            r"360 values outside the physical range \[-100, 100\] %, first -1e\+308",
        ),
        (
            {"strain": np.full((5, 4, 6, 3), 100.5)},
            r"outside the physical range \[-100, 100\] %, first 100\.5 % at ar=",
        ),
        ({"tendons": ("supraspinatus", "deltoid", "teres_minor")}, r"unknown tendon.*'deltoid'.*known"),
        ({"tendons": ("supraspinatus", "teres_minor", "supraspinatus")}, "duplicate tendon"),
        ({"tendons": ()}, "tendons is empty"),
        ({"meta": {"model": "x"}}, "meta must be a StrainMapMeta"),
    ],
)
def test_invalid_sets_are_refused_with_a_message_naming_the_problem(changes: dict, message: str) -> None:
    with pytest.raises(StrainMapError, match=message):
        small_set(**changes)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"activation": 1.5}, "activation: Input should be less than or equal to 1"),
        ({"activation": float("nan")}, "activation"),
        ({"speed": -1.0}, "speed: Input should be greater than or equal to 0"),
        ({"load": float("inf")}, "load"),
        ({"created": "2024-01-01T00:00:00+02:00"}, "created: .*UTC"),
        ({"colour": "red"}, "colour: Extra inputs are not permitted"),
    ],
)
def test_invalid_meta_raises_strainmap_error(fields: dict, message: str) -> None:
    with pytest.raises(StrainMapError, match=message):
        StrainMapMeta(**{"model": "m", "activation": 0.0, "source": "test", **fields})


def test_arrays_are_read_only_copies() -> None:
    strain = np.ones((5, 4, 6, 3))
    maps = small_set(strain=strain)
    strain[0, 0, 0, 0] = 99.0
    assert maps.strain[0, 0, 0, 0] == 1.0
    for name in ("ar", "pe", "se", "strain"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(maps, name)[0] = 0.0
    assert maps.ar_step == pytest.approx(4.6) and maps.pe_step == 2.5 and maps.se_step == pytest.approx(3.3)
    assert "source='test'" in repr(maps) and len(repr(maps)) < 300


# --- interpolation ----------------------------------------------------------------------------------


def grid_poses(maps: StrainMapSet) -> np.ndarray:
    return np.stack(np.meshgrid(maps.ar, maps.pe, maps.se, indexing="ij"), axis=-1).reshape(-1, 3)  # (n, 3)


def test_interpolation_is_exact_at_grid_points_and_combined_at_matches_combined() -> None:
    maps = small_set()
    poses = grid_poses(maps)
    assert np.array_equal(maps.strain_at(poses).reshape(maps.strain.shape), maps.strain)
    combined = maps.combined().reshape(-1)
    for pose, expected in zip(poses[::7], combined[::7], strict=True):
        assert maps.combined_at(pose) == expected
    assert np.array_equal(maps.combined_along(poses), combined)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 3), st.integers(0, 2), st.integers(0, 4), st.integers(0, 2), st.floats(0.0, 1.0))
def test_interpolation_is_linear_along_each_axis(i: int, j: int, k: int, axis: int, t: float) -> None:
    maps = small_set()
    lo = np.array([i, j, k])
    hi = lo + np.eye(3, dtype=int)[axis]
    pose = np.array([maps.ar[i], maps.pe[j], maps.se[k]])
    pose[axis] += t * (maps.ar_step, maps.pe_step, maps.se_step)[axis]
    expected = (1 - t) * maps.strain[tuple(lo)] + t * maps.strain[tuple(hi)]
    np.testing.assert_allclose(maps.strain_at(pose), expected, rtol=1e-9, atol=1e-9)


def test_interpolation_at_a_cell_centre_is_the_mean_of_its_corners() -> None:
    maps = small_set()
    centre = [maps.ar[1] + maps.ar_step / 2, maps.pe[2] + maps.pe_step / 2, maps.se[3] + maps.se_step / 2]
    corners = maps.strain[1:3, 2:4, 3:5].reshape(-1, 3).mean(axis=0)
    np.testing.assert_allclose(maps.strain_at(centre), corners, rtol=1e-12)


def test_poses_outside_the_grid_are_clamped_to_its_edges() -> None:
    maps = small_set()
    inside = np.array([maps.ar[2], maps.pe[1], maps.se[4]])
    for axis, values in enumerate((maps.ar, maps.pe, maps.se)):
        for beyond, edge in ((values[0] - 50.0, values[0]), (values[-1] + 1e6, values[-1])):
            out, clamped = inside.copy(), inside.copy()
            out[axis], clamped[axis] = beyond, edge
            assert np.array_equal(maps.strain_at(out), maps.strain_at(clamped))


def test_combined_is_the_max_over_all_tendons_or_a_subset() -> None:
    maps = small_set()
    assert np.array_equal(maps.combined(), maps.strain.max(axis=-1))
    assert np.array_equal(maps.combined(["subscapularis", "supraspinatus"]), maps.strain[..., [2, 0]].max(-1))
    pose = [1.0, 3.3, 7.7]
    assert maps.combined_at(pose, ["infraspinatus"]) == maps.strain_at(pose)[1]
    assert maps.combined_at(pose) == maps.strain_at(pose).max()
    with pytest.raises(StrainMapError, match=r"'teres_minor'.*available: \('supraspinatus'"):
        maps.combined(["teres_minor"])


def test_paths_and_bad_poses() -> None:
    maps = small_set()
    path = np.array([[0.0, 1.0, 2.0], [5.0, 6.0, 7.0], [-100.0, 0.0, 0.0]])
    rows = maps.strain_at(path)
    assert rows.shape == (3, 3)
    assert np.array_equal(rows[1], maps.strain_at(path[1]))
    for bad in ([1.0, 2.0], [[[1.0, 2.0, 3.0]]], [np.nan, 0.0, 0.0]):
        with pytest.raises(StrainMapError, match="alpha_deg"):
            maps.strain_at(bad)


def test_map_index_and_slice() -> None:
    maps = small_set()
    assert [maps.map_index(a) for a in (-100.0, -7.3, -5.0, -4.9, 11.1, 50.0)] == [0, 0, 0, 1, 4, 4]
    pe, se, strain = maps.slice_ar(3)
    assert pe is maps.pe and se is maps.se and np.array_equal(strain, maps.strain[3])
    with pytest.raises(StrainMapError, match=r"valid: 0\.\.4"):
        maps.slice_ar(5)


# --- BATON reference maps ---------------------------------------------------------------------------


def test_baton_import_matches_its_readme(baton_maps: StrainMapSet) -> None:
    assert baton_maps.strain.shape == (48, 45, 36, 4)
    assert baton_maps.tendons == TENDONS
    assert np.array_equal(baton_maps.ar, np.arange(-90, 102, 4)) and baton_maps.ar[-1] == 98
    assert np.array_equal(baton_maps.pe, np.arange(-20, 160, 4))
    assert np.array_equal(baton_maps.se, np.arange(0, 144, 4))
    assert (baton_maps.meta.source, baton_maps.meta.activation) == ("baton", 0.0)
    # README ranges, to 2 decimals (its IS max 8.37 is 8.3646 in the data, hence abs=0.01).
    readme = {"infraspinatus": (0.21, 8.37), "supraspinatus": (0.19, 4.29)}
    readme |= {"subscapularis": (0.22, 2.64), "teres_minor": (0.00, 0.72)}
    for tendon, (lo, hi) in readme.items():
        s = baton_maps.strain[..., TENDONS.index(tendon)]
        assert (s.min(), s.max()) == (pytest.approx(lo, abs=0.01), pytest.approx(hi, abs=0.01)), tendon
    assert np.mean(baton_maps.combined() > 2.4) == pytest.approx(0.19, abs=0.005)


def test_baton_import_names_missing_files_and_wrong_shapes(baton_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "SS_0.npy").write_bytes((baton_dir / "strain_maps" / "SS_0.npy").read_bytes())
    with pytest.raises(StrainMapError, match=r"missing .*\['IS_0.npy', 'SuS_0.npy', 'TM_0.npy'\]"):
        StrainMapSet.from_baton(tmp_path)
    for stem in ("IS_0", "SuS_0", "TM_0"):
        np.save(tmp_path / f"{stem}.npy", np.zeros((48, 45, 35)))
    with pytest.raises(StrainMapError, match=r"IS_0.npy has shape \(48, 45, 35\), expected \(48, 45, 36\)"):
        StrainMapSet.from_baton(tmp_path)


# --- the shipped demo maps (generated from the built-in model; see tests/test_biomech_demo.py) ---------


def test_shipped_demo_files_are_opensim_maps_of_the_demo_patient() -> None:
    shipped = StrainMapSet.load(DEMO / "strainmaps.npz")
    patient = json.loads((DEMO / "patient.json").read_text())
    assert patient["id"] == "demo" and patient["threshold_percent"] == 2.4
    assert shipped.meta.source == "opensim" and "built-in" in shipped.meta.model
    assert shipped.meta.details["upper_arm_length_m"] == patient["upper_arm_length_m"]
    assert (shipped.ar[0], shipped.ar[-1], shipped.pe[-1], shipped.se[-1]) == (-90, 90, 156, 140)
    assert shipped.strain.shape == (46, 45, 36, 4)


def test_a_zip_that_is_not_npz_is_refused(tmp_path: Path) -> None:
    with zipfile.ZipFile(tmp_path / "other.npz", "w") as z:
        z.writestr("readme.txt", "hello")
    with pytest.raises(StrainMapError, match="no header"):
        StrainMapSet.load(tmp_path / "other.npz")
