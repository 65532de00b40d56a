"""Hostile strain-map files for the tests: a zip bomb (a small .npz whose member expands to gigabytes) and a
.npy member whose header declares more data than it holds. Written in a stream: the test never holds them."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

_CHUNK = bytes(16 << 20)


def _npy(array: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def _small_members(zf: zipfile.ZipFile) -> None:
    header = {"format": "cuffguard-strainmap", "version": 2, "tendons": ["supraspinatus"], "meta": [{}]}
    for name, array in (("ar", np.zeros(2)), ("pe", np.zeros(2)), ("se", np.zeros(2)),
                        ("valid", np.ones((1, 2, 2, 2), bool)), ("header", np.array(json.dumps(header)))):  # fmt: skip
        zf.writestr(f"{name}.npy", _npy(array))


def write_zip_bomb(path: Path, expanded_bytes: int) -> Path:
    """A version-2 strain-map file whose strain member is `expanded_bytes` of zeros (deflated ~1000 times)."""
    n = expanded_bytes // 8
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        _small_members(zf)
        with zf.open("strain.npy", "w", force_zip64=True) as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (1, 1, 1, n, 1)})
            left = n * 8
            while left > 0:
                f.write(_CHUNK[: min(left, len(_CHUNK))])
                left -= len(_CHUNK)
    return path


def write_lying_header(path: Path) -> Path:
    """A version-2 strain-map file whose strain member declares 8 TB of float64 and holds 8 bytes."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        _small_members(zf)
        with zf.open("strain.npy", "w") as f:
            shape = (1, 1000, 1000, 1000, 1000)
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": shape})
            f.write(bytes(8))
    return path
