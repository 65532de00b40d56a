"""Strain-map files that would take the reader's memory: refused from the zip directory, before decompressing
(controller/maps/file.py, check_archive)."""

from __future__ import annotations

import tracemalloc
import zipfile
from pathlib import Path

import pytest
from maps_bombs import write_lying_header, write_zip_bomb

from controller.errors import StrainMapError
from controller.maps import StrainMapSet
from controller.maps.file import MAX_EXPANDED_BYTES, MAX_MEMBERS

DEMO = Path(__file__).resolve().parents[1] / "profiles" / "demo" / "strainmaps.npz"


def test_a_zip_bomb_is_refused_unread(tmp_path: Path) -> None:
    bomb = write_zip_bomb(tmp_path / "bomb.npz", 1 << 30)
    assert bomb.stat().st_size < 2 << 20  # about 1 MB on disk, 1 GiB when read
    tracemalloc.start()
    try:
        with pytest.raises(StrainMapError, match=r"would expand to 1024 MiB .* more than the 512 MiB"):
            StrainMapSet.load(bomb)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 8 << 20  # numpy's allocations are traced too: nothing near the 1 GiB was made


def test_a_member_declaring_more_than_it_holds_is_refused(tmp_path: Path) -> None:
    with pytest.raises(StrainMapError, match=r"strain.npy declares 8000000000000 bytes of data but holds 136"):
        StrainMapSet.load(write_lying_header(tmp_path / "lie.npz"))


def test_too_many_members_are_refused_before_the_directory_is_read(tmp_path: Path) -> None:
    path = tmp_path / "many.npz"
    with zipfile.ZipFile(path, "w") as zf:
        for k in range(MAX_MEMBERS + 1):
            zf.writestr(f"m{k}.npy", b"")
    with pytest.raises(StrainMapError, match=f"{MAX_MEMBERS + 1} members, a strain-map file has at most"):
        StrainMapSet.load(path)


def test_the_demo_maps_are_well_within_the_bound() -> None:
    with zipfile.ZipFile(DEMO) as zf:
        assert sum(i.file_size for i in zf.infolist()) < MAX_EXPANDED_BYTES / 50
    assert StrainMapSet.load(DEMO).strain.size > 0
