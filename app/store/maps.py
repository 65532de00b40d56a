"""Strain-map files of a patient: import (validated), list, fetch, delete.

Files live in DATA/maps/ under names the server chooses (<random hex>.npz); the uploaded file name is kept
only as a display label, sanitised, and never used as a path. An import is written to DATA/tmp/, validated
with StrainMapSet.load_levels, fsynced and renamed into DATA/maps/, then recorded in one transaction: if
anything fails, the file is removed and nothing is stored. A crash between the rename and the commit leaves
an orphan file, which sweep_orphans() removes at the next start.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import secrets
from pathlib import Path
from typing import IO, Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.errors import Conflict, InvalidInput, NotFound, TooLarge
from app.store.patients import get_active_patient, get_patient
from app.store.tables import StrainMapFile
from app.store.usage import sessions_using_maps
from controller.maps import StrainMapSet

_CHUNK = 1 << 20
_FILE_NAME = re.compile(r"^[0-9a-f]{32}\.npz$")


def safe_label(name: str | None) -> str:
    """A display label from an uploaded file name: its last path part, harmless characters only."""
    base = re.split(r"[\\/]", name or "")[-1]
    label = re.sub(r"[^A-Za-z0-9._ -]", "_", base).strip(" .")[:200]
    return label or "strainmaps.npz"


def stored_path(maps_dir: Path, row: StrainMapFile) -> Path:
    if not _FILE_NAME.match(row.file_name):  # defence in depth: the server wrote it, so this never fires
        raise RuntimeError(f"stored map file name {row.file_name!r} is not one the server makes")
    return maps_dir / row.file_name


def _copy_limited(source: IO[bytes], target: Path, max_bytes: int) -> tuple[int, str]:
    digest = hashlib.sha256()
    size = 0
    with open(target, "xb") as out:
        while chunk := source.read(_CHUNK):
            size += len(chunk)
            if size > max_bytes:
                raise TooLarge(f"the file is larger than {max_bytes} bytes", field="body.file")
            digest.update(chunk)
            out.write(chunk)
        out.flush()
        os.fsync(out.fileno())
    return size, digest.hexdigest()


def _describe(sets: list[StrainMapSet]) -> dict[str, Any]:
    first = sets[0]
    grid = {
        name: {"first_deg": float(ax[0]), "last_deg": float(ax[-1]), "step_deg": step, "count": int(ax.size)}
        for name, ax, step in (("ar", first.ar, first.ar_step), ("pe", first.pe, first.pe_step),
                               ("se", first.se, first.se_step))
    }  # fmt: skip
    levels = [
        {**s.meta.model_dump(mode="json", include={"model", "activation", "speed", "load", "source", "created"}),
         "invalid_poses": s.n_invalid}
        for s in sets
    ]  # fmt: skip
    return {"tendons": list(first.tendons), "grid": grid, "levels": levels}


def import_maps(
    db: Session, maps_dir: Path, tmp_dir: Path, patient_id: int, source: IO[bytes], label: str | None, by: str,
    max_bytes: int,
) -> StrainMapFile:  # fmt: skip
    get_active_patient(db, patient_id)
    file_name = f"{secrets.token_hex(16)}.npz"
    tmp = tmp_dir / f"upload-{file_name}"
    final = maps_dir / file_name
    try:
        size, sha256 = _copy_limited(source, tmp, max_bytes)
        try:
            sets = StrainMapSet.load_levels(tmp)
        except Exception as exc:  # a hostile or broken upload: any failure to read it is the file's fault
            detail = str(exc).replace(str(tmp), "the file")
            raise InvalidInput(f"not a valid cuffguard strain-map file: {detail}", field="body.file") from exc
        os.replace(tmp, final)
        row = StrainMapFile(
            patient_id=patient_id, file_name=file_name, label=safe_label(label), sha256=sha256, size_bytes=size,
            created_by=by, **_describe(sets),
        )  # fmt: skip
        db.add(row)
        db.commit()
        return row
    except BaseException:
        db.rollback()
        for path in (tmp, final):
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
        raise


def list_maps(db: Session, patient_id: int) -> list[StrainMapFile]:
    get_patient(db, patient_id)
    return list(
        db.scalars(select(StrainMapFile).where(StrainMapFile.patient_id == patient_id).order_by(StrainMapFile.id))
    )


def get_maps(db: Session, patient_id: int, map_id: int) -> StrainMapFile:
    get_patient(db, patient_id)
    row = db.get(StrainMapFile, map_id)
    if row is None or row.patient_id != patient_id:
        raise NotFound(f"patient {patient_id} has no strain maps {map_id}", field="map_id")
    return row


def latest_maps(db: Session, patient_id: int) -> StrainMapFile:
    rows = list_maps(db, patient_id)
    if not rows:
        raise NotFound(
            f"patient {patient_id} has no strain maps yet: import a file or generate them under Strain maps",
            field="map_id",
        )
    return rows[-1]


def delete_maps(db: Session, maps_dir: Path, patient_id: int, map_id: int) -> None:
    row = get_maps(db, patient_id, map_id)
    users = sessions_using_maps(db, map_id)
    if users:
        raise Conflict(f"strain maps {map_id} are in use by {', '.join(users)}; stop those sessions first")
    path = stored_path(maps_dir, row)
    db.delete(row)
    db.commit()
    with contextlib.suppress(FileNotFoundError):
        path.unlink()


def sweep_orphans(db: Session, maps_dir: Path, tmp_dir: Path) -> list[str]:
    """Remove map files that no row records (left by a crash mid-import) and stale uploads. Returns their names."""
    known = set(db.scalars(select(StrainMapFile.file_name)))
    removed = []
    for path in [*maps_dir.iterdir(), *tmp_dir.iterdir()]:
        if path.is_file() and (path.parent == tmp_dir or path.name not in known):
            path.unlink()
            removed.append(path.name)
    return removed
