"""The session server: live telemetry latency from the control process to WebSocket clients (3 clients), and
requests per second reading a patient. Starts its own server on a temporary data folder.

    .venv/bin/python -m bench.server [--seconds 15]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
from websockets.sync.client import connect

REPO = Path(__file__).resolve().parents[1]
PASSWORD = "bench-clinician-password"


def start_server(data: Path) -> tuple[subprocess.Popen[str], str]:
    env = {**os.environ, "CUFFGUARD_ADMIN_PASSWORD": PASSWORD}
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", "0", "--data", str(data)],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
    )  # fmt: skip
    assert proc.stdout is not None
    for line in proc.stdout:
        match = re.search(r"serving on (http://\S+)", line)
        if match:
            threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()  # type: ignore[union-attr]
            return proc, match.group(1)
    raise RuntimeError("the server did not start")


def login(url: str) -> tuple[httpx.Client, str]:
    """A client of the server at `url` logged in as the clinician, and its bearer token."""
    api = httpx.Client(base_url=url, timeout=30)
    token = str(
        api.post("/api/auth/token", data={"username": "clinician", "password": PASSWORD}).json()["access_token"]
    )
    api.headers["Authorization"] = f"Bearer {token}"
    return api, token


def bench_server(seconds: float = 15.0) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_server(Path(tmp) / "data")
        try:
            api, token = login(url)
            body = {"patient_id": 1, "scenario": "exp3", "realtime": True, "duration_s": seconds + 5, "rate_hz": 500}
            sid = api.post("/api/sessions", json=body).json()["id"]
            latencies: list[list[float]] = [[], [], []]

            def client(k: int) -> None:
                live = url.replace("http://", "ws://") + f"/api/sessions/{sid}/live?token={token}"
                with connect(live, open_timeout=10) as ws:
                    end = time.monotonic() + seconds + 3
                    while time.monotonic() < end:
                        try:
                            message = json.loads(ws.recv(timeout=5))
                        except Exception:
                            return
                        if "wall_ns" in message:
                            latencies[k].append((time.time_ns() - message["wall_ns"]) / 1e6)

            threads = [threading.Thread(target=client, args=(k,)) for k in range(3)]
            for t in threads:
                t.start()
            time.sleep(1.0)
            api.post(f"/api/sessions/{sid}/start")
            for t in threads:
                t.join()
            api.post(f"/api/sessions/{sid}/stop")
            status = api.get(f"/api/sessions/{sid}").json()
            every = np.concatenate([np.array(x) for x in latencies if x]) if any(latencies) else np.zeros(0)
            print(f"\n== live telemetry, 3 WebSocket clients, {seconds:g} s of a 500 Hz session (target p95 <= 50 ms)")
            if len(every):
                rates = [len(x) / seconds for x in latencies]
                print(
                    f"  latency control process -> client: median {np.median(every):.1f} ms, "
                    f"p95 {np.percentile(every, 95):.1f} ms, max {every.max():.1f} ms; "
                    f"{', '.join(f'{r:.0f}' for r in rates)} messages/s per client; session {status['status']}"
                )
            rps = []
            for _ in range(3):
                n, t0 = 0, time.perf_counter()
                while time.perf_counter() - t0 < 2.0:
                    assert api.get("/api/patients/1").status_code == 200
                    n += 1
                rps.append(n / (time.perf_counter() - t0))
            print(f"== GET /api/patients/1, one client, 3 x 2 s: median {statistics.median(rps):.0f} requests/s")
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.server", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=15.0, help="seconds of telemetry to measure")
    bench_server(parser.parse_args().seconds)


if __name__ == "__main__":
    main()
