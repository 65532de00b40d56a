"""Generate strain-map sets from an OpenSim model: parallel over AR slices, resumable, atomic.

generate(request, out, workers) computes every AR map of the grid, all its activation levels at once, with a
StrainEvaluator per process: in this process (one worker, no scheduler), or on a Dask distributed cluster
(controller.biomech.cluster: a local one of `workers` processes, or the cluster at `scheduler`; OpenSim
objects do not cross processes, each worker builds the model from the picklable ModelSpec). It shows a tqdm
progress bar with an ETA, and writes the file with every level at once (StrainMapSet's format, atomically).
Finished slices go to a checkpoint beside `out` (controller.biomech.checkpoint) at most every CHECKPOINT_S
seconds and on Ctrl-C or an error; a rerun of the same request resumes from it; it is removed on success.
Ctrl-C never leaves a partial `out`. The metadata's details carry the request's key (its identity).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np
from distributed import Client
from numpy.typing import NDArray
from tqdm import tqdm

from controller.biomech.checkpoint import Checkpoint
from controller.biomech.cluster import SliceResult, SliceTask, open_cluster, run_slices
from controller.biomech.evaluator import BUILTIN, INVALID_REASONS, VALID, ModelSpec, StrainEvaluator
from controller.biomech.grid import check_activations
from controller.biomech.model_builtin import BUILTIN_LABEL, BUILTIN_NAME
from controller.errors import BiomechError
from controller.maps import StrainMapMeta, StrainMapSet, save_levels

CHECKPOINT_S = 5.0
FloatArray = NDArray[np.float64]


class GenerationRequest(NamedTuple):
    """A grid (degrees), activation levels (0..1), speed (deg/s) and load (N) for a model spec."""

    spec: ModelSpec
    ar: FloatArray
    pe: FloatArray
    se: FloatArray
    activations: tuple[float, ...] = (0.0,)
    speed_deg_s: float = 0.0
    load_n: float = 0.0

    def key(self) -> str:
        """A digest of everything that changes the result (the checkpoint's identity)."""
        # the model's identity, not only its name: the built-in model's version, or the file's content (a
        # checkpoint of an older built-in model or of an edited .osim must not be resumed into new maps)
        spec = self.spec
        model = BUILTIN_NAME if spec.model == BUILTIN else hashlib.sha256(Path(spec.model).read_bytes()).hexdigest()
        text = json.dumps(
            [
                repr(spec),
                model,
                *(a.tolist() for a in (self.ar, self.pe, self.se)),
                self.activations,
                self.speed_deg_s,
            ],
            default=str,
        )
        return hashlib.sha256(f"{text}|{self.load_n}".encode()).hexdigest()[:16]


def check_request(request: GenerationRequest) -> None:
    """BiomechError for conditions this generator cannot compute (it says why)."""
    check_activations(request.activations)
    if request.speed_deg_s != 0.0:
        raise BiomechError(
            f"speed {request.speed_deg_s:g} deg/s: only quasi-static maps (speed 0) are computed; a speed needs a"
            " direction of motion per pose, which a strain map does not have, and OpenSim 4.6's fibre equilibrium"
            " of these elastic-tendon muscles gives the same strain at any coordinate speed (docs/biomech.md)"
        )
    if request.load_n != 0.0:
        raise BiomechError(
            f"load {request.load_n:g} N: only load 0 is computed (the robot carries the arm's weight); a held load"
            " needs the muscle activations that resist it (static optimisation), not yet implemented"
        )


def _run(
    tasks: list[SliceTask],
    evaluator: StrainEvaluator,
    workers: int,
    scheduler: str | None,
    client: Client | None,
) -> Iterator[SliceResult]:
    if client is not None:
        yield from run_slices(client, evaluator.spec, tasks)
    elif workers > 1 or scheduler is not None:
        with open_cluster(workers, scheduler) as own:
            yield from run_slices(own, evaluator.spec, tasks)
    else:
        for i, ar, pe, se, activations in tasks:
            yield i, evaluator.slice_levels(ar, pe, se, activations)


def generate(
    request: GenerationRequest,
    out: str | Path,
    workers: int = 1,
    progress: bool = True,
    on_progress: Callable[[int, int], None] | None = None,
    scheduler: str | None = None,
    client: Client | None = None,
) -> list[StrainMapSet]:
    """Compute every level of `request` and write them to `out` (see the module docstring).

    on_progress(done_poses, total_poses) is called after every finished slice (for a server job's progress).
    Parallel: `workers` > 1 starts a local Dask cluster of that many processes for this run, `scheduler` (an
    address) uses that cluster instead, and `client` (an open distributed.Client, e.g. one for a whole cohort)
    uses that; with none of them the slices run in this process.
    """
    check_request(request)
    out = Path(out)
    if not out.parent.is_dir():
        raise BiomechError(f"output folder {out.parent} does not exist")
    if workers < 1:
        raise BiomechError(f"workers must be >= 1, got {workers}")
    evaluator = StrainEvaluator(request.spec)  # validates the model, coordinates and muscles up front
    levels = request.activations
    shape = (len(levels), len(request.ar), len(request.pe), len(request.se), len(evaluator.tendons))
    ckpt = Checkpoint(Checkpoint.path_for(out), request.key(), shape)
    # one task per AR map with all its levels (the paths are computed once for all of them); an AR map is
    # redone whole if a level of it is missing from the checkpoint (only after an interruption)
    tasks: list[SliceTask] = [
        (i, float(ar), request.pe, request.se, levels) for i, ar in enumerate(request.ar) if not ckpt.done[:, i].all()
    ]
    n_map = len(request.pe) * len(request.se)  # poses of one (level, AR) map
    n_slice = n_map * len(levels)  # poses of one task, all levels
    bar = tqdm(total=len(tasks) * n_slice, unit="pose", disable=not progress, desc=out.name, smoothing=0.1)
    last = time.monotonic()
    try:
        for i, per_level in _run(tasks, evaluator, workers, scheduler, client):
            for lv, (strain, codes) in enumerate(per_level):
                ckpt.record(lv, i, strain, codes)
            bar.update(n_slice)
            if on_progress is not None:
                on_progress(int(ckpt.done.sum()) * n_map, ckpt.done.size * n_map)
            if time.monotonic() - last > CHECKPOINT_S:
                ckpt.save()
                last = time.monotonic()
    except BaseException:
        if tasks and ckpt.done.any():
            ckpt.save()  # what is finished survives Ctrl-C or a crash; `out` is not touched
        raise
    finally:
        bar.close()
    sets = [_level_set(request, evaluator, ckpt, lv) for lv in range(len(levels))]
    save_levels(out, sets)
    ckpt.remove()
    return sets


def _level_set(request: GenerationRequest, evaluator: StrainEvaluator, ckpt: Checkpoint, lv: int) -> StrainMapSet:
    codes = ckpt.codes[lv]
    valid = codes == VALID
    bad = np.argwhere(~valid)
    grid = (request.ar, request.pe, request.se)
    invalid = tuple(tuple(float(grid[d][idx[d]]) for d in range(3)) for idx in bad)
    counts = {INVALID_REASONS[c]: int(np.count_nonzero(codes == c)) for c in INVALID_REASONS}
    label = BUILTIN_LABEL if request.spec.model == "built-in" else f"opensim {Path(request.spec.model).name}"
    meta = StrainMapMeta(
        model=label,
        activation=request.activations[lv],
        speed=request.speed_deg_s,
        load=request.load_n,
        source="opensim",
        invalid_poses=invalid,
        details={**evaluator.describe(), "invalid_counts": counts, "request_key": request.key()},
    )
    strain = np.where(valid[..., None], ckpt.strain[lv], np.nan)
    return StrainMapSet(request.ar, request.pe, request.se, evaluator.tendons, strain, meta, valid)
