"""The strain-map file: one versioned format, atomic writes, validated reads.

Format "cuffguard-strainmap", version 2: a .npz (zip of .npy members, np.savez_compressed, lossless; read
with allow_pickle=False) holding one or more levels (one strain-map set per muscle activation) on one grid:
    ar, pe, se   (n_ar,), (n_pe,), (n_se,) float64, degrees
    strain       (n_levels, n_ar, n_pe, n_se, n_tendons) float64, percent
    valid        (n_levels, n_ar, n_pe, n_se) bool: False where the pose could not be computed
    header       0-d unicode array: JSON {"format": "cuffguard-strainmap", "version": 2,
                 "tendons": [names in the order of strain's last axis], "meta": [{StrainMapMeta fields}, ...]}
Version 1 (still read): one level; strain (n_ar, n_pe, n_se, n_tendons), no valid member (every pose
valid), "meta" one object. read_strainmap_file() returns every version in the version-2 shapes.
This module knows the container, not the meaning: StrainMapSet builds and validates the content.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controller.atomic_file import atomic_write
from controller.errors import StrainMapError

FloatArray = NDArray[np.float64]

FILE_FORMAT = "cuffguard-strainmap"
FILE_VERSION = 2
ARRAY_MEMBERS = ("ar", "pe", "se", "strain", "valid")
_V1_MEMBERS = ("ar", "pe", "se", "strain")


def write_strainmap_file(
    path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], header: Mapping[str, Any]
) -> None:
    """Atomically write the ARRAY_MEMBERS arrays and header (tendons, meta list) as a version-2 file at path."""
    if set(arrays) != set(ARRAY_MEMBERS):
        raise StrainMapError(f"arrays must be exactly {ARRAY_MEMBERS}, got {sorted(arrays)}")
    full_header = {"format": FILE_FORMAT, "version": FILE_VERSION, **header}
    members = {**arrays, "header": np.array(json.dumps(full_header))}
    atomic_write(path, lambda f: np.savez_compressed(f, allow_pickle=False, **members))


def read_strainmap_file(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header without format and version, arrays) of a strain-map file, in the version-2 shapes.

    StrainMapError if the file is missing, not a strain-map file, of a newer version, or corrupt.
    """
    path = Path(path)
    if not path.is_file():
        raise StrainMapError(f"no strain-map file at {path}")
    try:
        npz = np.load(path, allow_pickle=False)
    except EOFError as e:
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (empty)") from e
    except (ValueError, zipfile.BadZipFile) as e:  # numpy says "pickled data" for anything it cannot parse
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (not a .npz archive, or truncated)") from e
    except OSError as e:
        raise StrainMapError(f"{path} cannot be read: {e}") from e
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (a bare .npy array, not a .npz)")
    with npz:
        try:
            header, version = _read_header(path, npz)
            names = ARRAY_MEMBERS if version >= 2 else _V1_MEMBERS
            expected = {*names, "header"}
            if set(npz.files) != expected:
                raise StrainMapError(f"{path} is corrupt: members {sorted(npz.files)}, expected {sorted(expected)}")
            arrays = {name: npz[name] for name in names}
        except StrainMapError:
            raise
        except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as e:
            raise StrainMapError(f"{path} is corrupt (a member cannot be read): {e}") from e
    for name, arr in arrays.items():
        expected_dtype = np.bool_ if name == "valid" else np.float64
        if arr.dtype != expected_dtype:
            raise StrainMapError(f"{path} is corrupt: {name} has dtype {arr.dtype}, expected {expected_dtype.__name__}")
    if version == 1:  # one level, every pose valid
        arrays["strain"] = arrays["strain"][None]
        arrays["valid"] = np.ones(arrays["strain"].shape[:-1], dtype=bool)
        header["meta"] = [header.get("meta")]
    if not isinstance(header.get("meta"), list) or not header["meta"]:
        raise StrainMapError(f"{path} is corrupt: its header has no list of level metadata")
    n = len(header["meta"])
    if (
        arrays["strain"].ndim != 5
        or arrays["strain"].shape[0] != n
        or arrays["valid"].shape != arrays["strain"].shape[:-1]
    ):
        raise StrainMapError(
            f"{path} is corrupt: strain {arrays['strain'].shape} and valid {arrays['valid'].shape}"
            f" do not fit {n} level(s)"
        )
    return header, arrays


def _read_header(path: Path, npz: np.lib.npyio.NpzFile) -> tuple[dict[str, Any], int]:
    if "header" not in npz.files:
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (no header member)")
    header = json.loads(str(npz["header"][()]))
    if not isinstance(header, dict) or header.get("format") != FILE_FORMAT:
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (format is not {FILE_FORMAT!r})")
    version = header.pop("version", None)
    del header["format"]
    if type(version) is not int or version < 1:
        raise StrainMapError(f"{path} is corrupt: format version {version!r} is not a positive integer")
    if version > FILE_VERSION:
        raise StrainMapError(
            f"{path} has format version {version}, newer than this cuffguard reads ({FILE_VERSION});"
            " upgrade cuffguard to load it"
        )
    return header, version
