"""The strain-map generation worker: `python -m app.jobs.worker JOB_DIR`.

Reads JOB_DIR/request.json (the grid as START:STOP:STEP degrees, activation levels, scaling to the patient),
runs controller.biomech.generation on the built-in shoulder model into JOB_DIR/maps.npz (on the Dask
cluster of the server's map_scheduler setting if it has one, else on this machine), and keeps
JOB_DIR/progress.json ({"done": poses, "total": poses}) up to date (atomically, at most every 0.2 s).
SIGTERM (cancel) and the death of the server (its parent) stop it: the generator keeps its finished slices in a
checkpoint beside maps.npz, so running the job again resumes. Exit status: 0 done, 3 bad request, 130 stopped.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path
from types import FrameType

from controller.atomic_file import atomic_write
from controller.errors import ControllerError

EXIT_BAD_REQUEST = 3
EXIT_STOPPED = 130


class Stopped(Exception):
    pass


def _stop(signum: int, frame: FrameType | None) -> None:
    raise Stopped(f"signal {signum}")


def run(job_dir: Path) -> int:
    from controller.biomech import CoordinateMap, GenerationRequest, ModelSpec, generate
    from controller.biomech.grid import parse_axis

    spec = json.loads((job_dir / "request.json").read_text(encoding="utf-8"))
    parent = os.getppid()
    last = 0.0

    def progress(done: int, total: int) -> None:
        nonlocal last
        if os.getppid() != parent:  # the server went away: stop, keeping the checkpoint
            raise Stopped("the server is gone")
        now = time.monotonic()
        if now - last >= 0.2 or done == total:
            data = json.dumps({"done": done, "total": total}).encode()
            atomic_write(job_dir / "progress.json", lambda f: f.write(data))
            last = now

    try:
        model = ModelSpec(
            coordinates=CoordinateMap(),
            upper_arm_length_m=spec.get("upper_arm_length_m"),
            body_mass_kg=spec.get("body_mass_kg"),
            scaling=spec.get("scaling", "uniform"),
        )
        ar, pe, se = (parse_axis(name, spec[name]) for name in ("ar", "pe", "se"))
        request = GenerationRequest(model, ar, pe, se, tuple(float(a) for a in spec["activations"]))
    except (ControllerError, KeyError, TypeError, ValueError) as exc:
        print(f"bad request: {exc}", file=sys.stderr)
        return EXIT_BAD_REQUEST
    try:
        workers = int(spec.get("workers", 1))
        scheduler = spec.get("scheduler")  # the server's CUFFGUARD_MAP_SCHEDULER, or None: this machine
        generate(
            request, job_dir / "maps.npz", workers=workers, progress=False, on_progress=progress, scheduler=scheduler
        )
    except (Stopped, KeyboardInterrupt) as exc:
        print(f"stopped: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    return 0


def main() -> int:
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    if len(sys.argv) != 2:
        print("usage: python -m app.jobs.worker JOB_DIR", file=sys.stderr)
        return 2
    return run(Path(sys.argv[1]))


if __name__ == "__main__":
    sys.exit(main())
