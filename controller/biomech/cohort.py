"""Strain maps for a cohort: many patients' scaled built-in models, several activation levels each, on one cluster.

    cuffguard maps cohort PATIENTS.csv --out DIR [--scheduler ADDRESS] [--workers N] [--ar/--pe/--se ...]
                          [--activation 0,0.2,...]

PATIENTS.csv: a header row with at least `id,upper_arm_length_m,body_mass_kg` (more columns may follow; a
`scaling` column, uniform or humerus, is used, the others are ignored); one patient per row. `read_patients`
validates every row before anything is computed (BiomechError naming the line and the field): ids are unique
file-name-safe names (letters, digits, `_.-`, at most 64), lengths and masses finite and within the bounds of
controller.body_size.

`generate_cohort` opens one Dask client (controller.biomech.cluster: a local cluster of `workers` processes, or
the cluster at `scheduler`) and computes each patient's maps into DIR/<id>.npz in turn with
controller.biomech.generation (atomic files, a checkpoint per patient, progress). A patient whose file holds
the same request (its key in the file's metadata) is skipped, so a rerun after a crash or Ctrl-C resumes: the
finished patients are kept, the interrupted one resumes from its checkpoint.
"""

from __future__ import annotations

import contextlib
import csv
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from controller.biomech.cluster import open_cluster
from controller.biomech.evaluator import ModelSpec
from controller.biomech.generation import GenerationRequest, generate
from controller.body_size import BodyMass, UpperArmLength
from controller.errors import BiomechError
from controller.maps import StrainMapSet

REQUIRED_COLUMNS = ("id", "upper_arm_length_m", "body_mass_kg")


class CohortPatient(BaseModel):
    """One row of PATIENTS.csv (other columns are ignored)."""

    model_config = ConfigDict(extra="ignore", frozen=True)
    id: str = Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$", description="file-name-safe patient id")
    upper_arm_length_m: UpperArmLength
    body_mass_kg: BodyMass
    scaling: Literal["uniform", "humerus"] = "uniform"


def read_patients(path: Path) -> list[CohortPatient]:
    """Every patient of the CSV at `path`, validated (see the module docstring)."""
    if not path.is_file():
        raise BiomechError(f"no patients file at {path}")
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        missing = [c for c in REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise BiomechError(f"{path}: missing column(s) {missing}; the header needs {','.join(REQUIRED_COLUMNS)}")
        patients: list[CohortPatient] = []
        for row in reader:
            values = {k: v.strip() for k, v in row.items() if k is not None and v is not None and v.strip()}
            try:
                patients.append(CohortPatient.model_validate(values))
            except ValidationError as e:
                err = e.errors()[0]
                field = ".".join(str(x) for x in err["loc"])
                raise BiomechError(f"{path} line {reader.line_num}: {field}: {err['msg']}") from None
    if not patients:
        raise BiomechError(f"{path}: no patients (a header row and one row per patient)")
    seen: set[str] = set()
    for p in patients:
        if p.id in seen:
            raise BiomechError(f"{path}: patient id {p.id!r} appears twice")
        seen.add(p.id)
    return patients


class CohortResult(NamedTuple):
    path: Path
    computed: bool  # False: the file already held this request


def _request(
    patient: CohortPatient, axes: Sequence[NDArray[np.float64]], activations: tuple[float, ...]
) -> GenerationRequest:
    spec = ModelSpec(
        upper_arm_length_m=patient.upper_arm_length_m, body_mass_kg=patient.body_mass_kg, scaling=patient.scaling
    )
    ar, pe, se = axes
    return GenerationRequest(spec, ar, pe, se, activations)


def _done(path: Path, key: str) -> bool:
    try:
        return StrainMapSet.load_levels(path)[0].meta.details.get("request_key") == key
    except (OSError, ValueError):
        return False


def generate_cohort(
    patients: Sequence[CohortPatient],
    out_dir: Path,
    axes: Sequence[NDArray[np.float64]],
    activations: tuple[float, ...] = (0.0,),
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
    on_patient: Callable[[CohortPatient, CohortResult], None] | None = None,
) -> list[CohortResult]:
    """Each patient's maps into out_dir/<id>.npz, in order (see the module docstring); on_patient after each."""
    if not out_dir.is_dir():
        raise BiomechError(f"output folder {out_dir} does not exist")
    requests = [_request(p, axes, activations) for p in patients]
    todo = [not _done(out_dir / f"{p.id}.npz", r.key()) for p, r in zip(patients, requests, strict=True)]
    results: list[CohortResult] = []
    with contextlib.ExitStack() as stack:
        client = stack.enter_context(open_cluster(workers, scheduler)) if any(todo) else None
        for p, r, compute in zip(patients, requests, todo, strict=True):
            target = out_dir / f"{p.id}.npz"
            if compute:
                generate(r, target, progress=progress, client=client)
            results.append(CohortResult(target, compute))
            if on_patient is not None:
                on_patient(p, results[-1])
    return results
