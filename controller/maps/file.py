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

A file is read only after its zip directory says it is safe to (check_archive): at most MAX_MEMBERS members,
whose declared sizes add up to at most MAX_EXPANDED_BYTES, each member's .npy header declaring no more data than
the member holds. Nothing is decompressed before that, so a small file that would expand to gigabytes (a zip
bomb) is refused with the sizes in the message, at the cost of reading its directory.
"""

from __future__ import annotations

import json
import math
import os
import struct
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
# The largest total the members of a file may expand to: a 1 deg grid (181 x 181 x 145 poses, 4 tendons) with
# three activation levels is 456 MB of float64 (the demo file: 2.5 MB per level on its 4 deg grid).
MAX_EXPANDED_BYTES = 512 << 20
MAX_MEMBERS = 16  # a version-2 file has 6
_EOCD = b"PK\x05\x06"  # a zip's end-of-central-directory record
_EOCD_SIZE = 22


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
    check_archive(path)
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


def check_archive(path: Path, max_expanded_bytes: int = MAX_EXPANDED_BYTES) -> None:
    """Refuse (StrainMapError) a file that is not a zip archive, or whose members would expand past
    max_expanded_bytes or past what their .npy headers declare, from its directory alone: nothing decompressed."""
    try:
        with open(path, "rb") as f:
            magic = f.read(6)
            count = _zip_entry_count(f)
    except OSError as e:
        raise StrainMapError(f"{path} cannot be read: {e}") from e
    if not magic:
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (empty)")
    if magic == b"\x93NUMPY":
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (a bare .npy array, not a .npz)")
    if count is None:
        raise StrainMapError(f"{path} is not a cuffguard strain-map file (not a .npz archive, or truncated)")
    if count > MAX_MEMBERS:
        raise StrainMapError(
            f"{path} is not a cuffguard strain-map file: its archive has {count} members, a strain-map file"
            f" has at most {MAX_MEMBERS}"
        )
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            expanded = sum(info.file_size for info in infos)
            packed = sum(info.compress_size for info in infos)
            if expanded > max_expanded_bytes:
                raise StrainMapError(
                    f"{path} would expand to {expanded / 2**20:.0f} MiB when read ({packed / 2**20:.1f} MiB"
                    f" compressed, {expanded / max(packed, 1):.0f} times), more than the"
                    f" {max_expanded_bytes / 2**20:.0f} MiB a strain-map file may hold: refused unread"
                )
            for info in infos:
                _check_npy_member(path, zf, info)
    except StrainMapError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as e:
        raise StrainMapError(f"{path} is corrupt (its archive cannot be read: {e})") from e


def _zip_entry_count(f: Any) -> int | None:
    """The number of members a zip's end-of-central-directory record declares (0xFFFF for a zip64 one), or
    None if the file has no such record (not a zip, or truncated)."""
    size = f.seek(0, os.SEEK_END)
    tail_size = min(size, _EOCD_SIZE + 0xFFFF)  # the record, and a comment of up to 64 KiB after it
    f.seek(size - tail_size)
    tail = f.read(tail_size)
    at = tail.rfind(_EOCD)
    if at < 0 or len(tail) - at < _EOCD_SIZE:
        return None
    return int(struct.unpack("<H", tail[at + 10 : at + 12])[0])


def _check_npy_member(path: Path, zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
    """Refuse a .npy member whose header declares more data than the member holds (decompresses its header only)."""
    if not info.filename.endswith(".npy"):
        return
    with zf.open(info) as member:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(member)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(member)
        else:
            return  # numpy's own reader checks the rest; the member's size bounds what it can read
    declared = math.prod(int(n) for n in shape) * dtype.itemsize
    if declared > info.file_size:
        raise StrainMapError(
            f"{path} is corrupt: its member {info.filename} declares {declared} bytes of data but holds"
            f" {info.file_size} bytes"
        )
