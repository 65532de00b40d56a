"""Where a generation's slices run in parallel: a Dask distributed cluster, local by default or a real one.

`open_cluster(workers, scheduler)` is a context manager giving a `distributed.Client`:
- scheduler None: a new LocalCluster on this machine of `workers` worker processes with one thread each (OpenSim
  objects are not thread-safe; one model per process), bound to 127.0.0.1 and spoken to over TLS with a temporary
  certificate that only this process holds, so no other local user or process can submit work to its workers
  (a Dask scheduler runs whatever it is sent). It is closed, and its workers stopped, on leaving.
- scheduler "tls://host:port" or "tcp://host:port": that scheduler, a real cluster whose workers have cuffguard
  installed; its security (TLS certificates, network) is its operator's, configured with Dask's own settings.

`run_slices(client, spec, tasks)` submits one task per AR slice (all its activation levels: the paths are
computed once for all of them) and yields each result as it completes. A worker that dies (killed, out of
memory) is restarted by its nanny and the scheduler runs its slices again elsewhere (Dask's `allowed_failures`,
3 by default, before a slice is given up and the run fails); a slice's result is keyed by its AR index, so a
slice run twice is recorded once. Each worker process keeps the StrainEvaluator of the last specs it computed
(building one takes about a second).
"""

from __future__ import annotations

import contextlib
from collections import OrderedDict
from collections.abc import Iterator

import numpy as np
from distributed import Client, LocalCluster, as_completed
from distributed.security import Security

from controller.biomech.evaluator import ModelSpec, StrainEvaluator
from controller.errors import BiomechError

SliceTask = tuple[int, float, np.ndarray, np.ndarray, tuple[float, ...]]  # AR index, AR deg, PE, SE, activations
SliceResult = tuple[int, list[tuple[np.ndarray, np.ndarray]]]  # AR index, per level: strain (n_pe, n_se, n_t) %, codes
_KEPT_EVALUATORS = 2  # per worker process: a cohort moves from patient to patient

_evaluators: OrderedDict[str, StrainEvaluator] = OrderedDict()


def _slice_on_worker(spec: ModelSpec, task: SliceTask) -> SliceResult:
    """Runs in a worker process: the slice with this process's evaluator of `spec`."""
    key = repr(spec)
    evaluator = _evaluators.pop(key, None) or StrainEvaluator(spec)
    _evaluators[key] = evaluator
    while len(_evaluators) > _KEPT_EVALUATORS:
        _evaluators.popitem(last=False)
    i, ar, pe, se, activations = task
    return i, evaluator.slice_levels(ar, pe, se, activations)


@contextlib.contextmanager
def open_cluster(workers: int, scheduler: str | None = None) -> Iterator[Client]:
    """A client of a new local cluster of `workers` processes (scheduler None) or of `scheduler`'s cluster."""
    if scheduler is not None:
        if not scheduler.startswith(("tcp://", "tls://")):
            raise BiomechError(f"scheduler {scheduler!r}: expected an address like tls://host:8786 or tcp://host:8786")
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError) as e:
            raise BiomechError(f"no Dask scheduler reachable at {scheduler}: {e}") from e
        with client:
            yield client
        return
    if workers < 1:
        raise BiomechError(f"workers must be >= 1, got {workers}")
    security = Security.temporary()  # a self-signed certificate held only by this process
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        protocol="tls",
        security=security,
        dashboard_address=None,
        silence_logs=40,  # logging.ERROR: a worker restart is reported by the run, not by a log flood
    )
    try:
        with Client(cluster, security=security) as client:
            yield client
    finally:
        cluster.close()


def run_slices(client: Client, spec: ModelSpec, tasks: list[SliceTask]) -> Iterator[SliceResult]:
    """Each task's result, as completed (see the module docstring); leaving early cancels the rest."""
    futures = [client.submit(_slice_on_worker, spec, task, pure=False) for task in tasks]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.cancel(futures)
