"""Shared fixtures: the BATON reference data (shared/reference/baton), skipped where it is absent.

The product must not need the reference data at run time (a fresh install has no ../shared), so every
test that uses it skips with a message saying where it looked; with CUFFGUARD_REQUIRE_REFERENCE=1 (CI, .ci/run)
it fails instead, so that CI never passes by skipping the validation against the reference data.

The marker `exclusive_cpu` (registered in pyproject.toml): scripts/test.sh runs the tests in two passes, first
every other test on 2 workers (pytest-xdist, `-n 2 --dist loadfile`: a test file's tests on one worker, each
worker with its own session fixtures, servers and temp folders), then the `exclusive_cpu` tests serially, with the
2 cores to themselves. A new test must carry it (`pytestmark = pytest.mark.exclusive_cpu` for a file, or
`@pytest.mark.exclusive_cpu` on the test, with a comment saying why) when what it asserts depends on real time, so
that a CPU-bound test on the other worker could make it fail: a real-time session that must not miss its deadlines
(the API's and the command line's sessions are real time unless asked otherwise: `"realtime": False`, `--fast`),
a rate or latency of real time (messages per wall-clock second, an answer within 1 ms), a bound on
`time.perf_counter()` or `time.monotonic()` that a busy neighbour could exceed (tens of milliseconds; not a
timeout of seconds that only guards against a hang), FRI over UDP at its send period. A test of a simulated
session (as fast as it goes), of a timeout of seconds or of anything without a clock does not carry it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NoReturn

import pytest
from browser import page  # noqa: F401  (a fixture: a fresh browser page; tests/browser.py)
from hypothesis import settings

from controller.maps import StrainMapSet

# CI and the test command are deterministic (derandomize: the same examples every run); set
# HYPOTHESIS_PROFILE=explore to search with fresh random examples and more of them.
settings.register_profile("deterministic", derandomize=True, deadline=None)
settings.register_profile("explore", max_examples=1000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))

BATON_DIR = Path(__file__).resolve().parents[2] / "shared" / "reference" / "baton"
TSM_MODEL = Path(__file__).resolve().parents[2] / "shared" / "reference" / "tsm" / "ThoracoscapularShoulderModel.osim"


def _reference_missing(message: str) -> NoReturn:
    """Skip, or fail where the reference data is required (CUFFGUARD_REQUIRE_REFERENCE=1)."""
    if os.environ.get("CUFFGUARD_REQUIRE_REFERENCE") == "1":
        pytest.fail(f"{message}; CUFFGUARD_REQUIRE_REFERENCE=1 requires it")
    pytest.skip(message)


@pytest.fixture(scope="session")
def baton_dir() -> Path:
    """The BATON reference folder (README.md, strain_maps/, models/)."""
    if not (BATON_DIR / "strain_maps").is_dir():
        _reference_missing(f"BATON reference data not found at {BATON_DIR} (shared/reference/baton is optional)")
    return BATON_DIR


@pytest.fixture(scope="session")
def tsm_model() -> Path:
    """The generic Thoracoscapular Shoulder Model (.osim) the built-in model is derived from."""
    if not TSM_MODEL.is_file():
        _reference_missing(f"generic Thoracoscapular model not found at {TSM_MODEL} (shared/reference/tsm is optional)")
    return TSM_MODEL


@pytest.fixture(scope="session")
def baton_maps(baton_dir: Path) -> StrainMapSet:
    """The BATON strain maps as a StrainMapSet (48 x 45 x 36 x 4, percent, activation 0)."""
    return StrainMapSet.from_baton(baton_dir / "strain_maps")
