"""The threshold history stays one unbroken chain (each entry's old is the previous entry's new) when many
changes of one patient's threshold arrive at once, as from several clinicians' screens or a script."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
from api_server import ServerProcess

pytest_plugins = ("conftest_api",)


def test_concurrent_threshold_changes_keep_the_history_chain(
    server: ServerProcess, api: httpx.Client, patient: dict[str, Any]
) -> None:
    pid = patient["id"]
    token = api.headers["Authorization"]
    values = [round(1.0 + 0.1 * k, 1) for k in range(50)]  # all within the clinical range

    def put(value: float) -> int:
        with httpx.Client(base_url=server.url, headers={"Authorization": token}, timeout=60) as client:
            body = {"overall_percent": value, "reason": f"concurrent {value}"}
            return client.put(f"/api/patients/{pid}/threshold", json=body).status_code

    with ThreadPoolExecutor(max_workers=16) as pool:
        codes = list(pool.map(put, values))
    assert codes == [200] * len(values)
    history = api.get(f"/api/patients/{pid}/threshold/history").json()
    assert len(history) == len(values)
    broken = [i for i in range(1, len(history)) if history[i]["old"] != history[i - 1]["new"]]
    assert broken == [], f"{len(broken)} of {len(history) - 1} entries break the chain"
    assert history[0]["old"] is None
    assert api.get(f"/api/patients/{pid}/threshold").json()["overall_percent"] == history[-1]["new"]["overall_percent"]
