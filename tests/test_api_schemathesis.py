"""Every operation of the OpenAPI schema fuzzed by schemathesis against a real server on its own data folder,
with valid (positive) and invalid (negative) inputs, then valid inputs on the demo patient; bounded (a few
examples per operation and mode: its length grows with the API, bounded by EXAMPLES, never timed): no input gives a
500.

(schemathesis' own pytest loader does not run under pytest 9 here, so the operations are driven through
their hypothesis strategies directly.)
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest
import schemathesis
from api_server import ADMIN_PASSWORD, DEMO_MAPS, ServerProcess
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error

pytest_plugins = ("conftest_api",)

EXAMPLES = 6


@pytest.fixture(scope="module")
def fuzz_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    proc = ServerProcess(tmp_path_factory.mktemp("fuzz-data")).start()
    yield proc
    proc.stop()


def _fuzz(operation: Any, mode: GenerationMode, url: str, token: str, pinned: dict[str, int] | None = None) -> None:
    @given(case=operation.as_strategy(generation_mode=mode, path_parameters=pinned))
    @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    def run(case: Any) -> None:
        case.call_and_validate(
            base_url=url, headers={"Authorization": f"Bearer {token}"}, checks=[not_a_server_error], timeout=30
        )

    try:
        run()
    except Unsatisfiable:
        assert mode is GenerationMode.NEGATIVE, operation.label  # nothing to get wrong: no parameters, no body


def test_no_input_gives_a_server_error(fuzz_server: ServerProcess) -> None:
    url = fuzz_server.url
    login = {"username": "clinician", "password": ADMIN_PASSWORD}
    token = httpx.post(f"{url}/api/auth/token", data=login).json()["access_token"]
    schema = schemathesis.openapi.from_dict(
        httpx.get(f"{url}/openapi.json", headers={"Authorization": f"Bearer {token}"}).json()
    )
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 15
    for operation in operations:
        for mode in GenerationMode:
            _fuzz(operation, mode, url, token)
    # then the demo patient (id 1) and a fresh copy of its maps, so that fuzzed bodies and queries reach the handlers;
    # the operations that remove or freeze things go last
    headers = {"Authorization": f"Bearer {token}"}
    httpx.post(f"{url}/api/patients/1/restore", headers=headers)
    with open(DEMO_MAPS, "rb") as f:
        map_id = httpx.post(f"{url}/api/patients/1/maps", headers=headers, files={"file": f}).json()["id"]
    last = ("DELETE", "POST /api/patients/{patient_id}/archive")
    for operation in sorted(operations, key=lambda op: any(op.label.startswith(x) for x in last)):
        params = {p.name for p in operation.path_parameters}
        if params:
            pinned = {k: v for k, v in {"patient_id": 1, "map_id": map_id}.items() if k in params}
            _fuzz(operation, GenerationMode.POSITIVE, url, token, pinned)
    assert "Traceback" not in fuzz_server.output(), fuzz_server.output()[-3000:]
