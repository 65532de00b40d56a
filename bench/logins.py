"""Safety commands and the API under a storm of logins: pause, resume and GET /api/users/me answered while 40
clients log in at once, again and again (argon2 each; wrong passwords, each client from its own address, so
that the rate limits refuse none), against the same requests on the idle server; then one Stop in the storm.
Starts its own server on a temporary data folder (from another checkout with --tree, for a before/after).

    .venv/bin/python -m bench.logins [--rounds 15] [--clients 40] [--tree DIR] [--no-session]
"""

from __future__ import annotations

import argparse
import itertools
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

from bench.server import PASSWORD, REPO


def start_server(data: Path, tree: Path) -> tuple[subprocess.Popen[str], str]:
    env = {**os.environ, "CUFFGUARD_ADMIN_PASSWORD": PASSWORD, "CUFFGUARD_VIEWER_PORT": "off"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", "0", "--data", str(data)],
        cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
    )  # fmt: skip
    assert proc.stdout is not None
    for line in proc.stdout:
        match = re.search(r"serving on (http://\S+)", line)
        if match:
            threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()  # type: ignore[union-attr]
            return proc, match.group(1)
    raise RuntimeError("the server did not start")


def _ms(api: httpx.Client, method: str, path: str) -> float:
    t0 = time.perf_counter()
    answer = api.request(method, path)
    assert answer.status_code in (200, 404), (path, answer.status_code, answer.text)
    return (time.perf_counter() - t0) * 1e3


def _round(api: httpx.Client, sid: int) -> dict[str, float]:
    return {
        "pause": _ms(api, "POST", f"/api/sessions/{sid}/pause"),
        "resume": _ms(api, "POST", f"/api/sessions/{sid}/resume"),
        "me": _ms(api, "GET", "/api/users/me"),
    }


def bench_logins(rounds: int = 15, clients: int = 40, tree: Path = REPO, session: bool = True) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_server(Path(tmp) / "data", tree)
        try:
            api = httpx.Client(base_url=url, timeout=120)
            form = {"username": "clinician", "password": PASSWORD}
            api.headers["Authorization"] = f"Bearer {api.post('/api/auth/token', data=form).json()['access_token']}"
            body = {"patient_id": 1, "scenario": "exp3", "realtime": False, "duration_s": 3600.0, "rate_hz": 200.0}
            sid = 999_999  # --no-session: no such session, the same checks and the same path to the answer (404)
            if session:
                sid = api.post("/api/sessions", json=body).json()["id"]
                assert api.post(f"/api/sessions/{sid}/start").status_code == 200
                time.sleep(2.0)
            idle = [_round(api, sid) for _ in range(rounds)]

            stop = threading.Event()
            counter = itertools.count()
            logins: list[tuple[int, float]] = []

            def storm(k: int) -> None:
                with httpx.Client(base_url=url, timeout=120) as client:
                    while not stop.is_set():
                        n = next(counter)
                        t0 = time.perf_counter()
                        answer = client.post(
                            "/api/auth/token", data={"username": f"storm{n}", "password": "wrong password"},
                            headers={"X-Forwarded-For": f"10.{n // 65536 % 256}.{n // 256 % 256}.{n % 256}"},
                        )  # fmt: skip
                        logins.append((answer.status_code, time.perf_counter() - t0))

            threads = [threading.Thread(target=storm, args=(k,), daemon=True) for k in range(clients)]
            for t in threads:
                t.start()
            time.sleep(2.0)  # the storm under way
            busy = [_round(api, sid) for _ in range(rounds)]
            stop_ms = _ms(api, "POST", f"/api/sessions/{sid}/stop")
            stop.set()
            for t in threads:
                t.join(timeout=120)
            codes = [c for c, _ in logins]
            what = f"session {sid}" if session else "no session (404s)"
            print(f"\n== {clients} clients logging in at once (argon2 each), {rounds} rounds, {what}; tree {tree}")
            print(
                f"  logins: {len(logins)} answered, {codes.count(401)} x 401, {codes.count(429)} x 429, "
                f"median {statistics.median(s for _, s in logins):.2f} s each"
            )
            for name in ("pause", "resume", "me"):
                a = statistics.median(r[name] for r in idle)
                b = statistics.median(r[name] for r in busy)
                worst = max(r[name] for r in busy)
                print(f"  {name:>6}: idle median {a:7.1f} ms; in the storm median {b:7.1f} ms (x{b / a:.1f}), "
                      f"max {worst:7.1f} ms")  # fmt: skip
            print(f"    stop: in the storm {stop_ms:.1f} ms")
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.logins", description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=15, help="pause/resume/me rounds, idle and in the storm")
    parser.add_argument("--clients", type=int, default=40, help="clients logging in at once")
    parser.add_argument("--tree", type=Path, default=REPO, help="the checkout to run the server from")
    parser.add_argument("--no-session", action="store_true", help="pause/resume/stop a session that does not exist")
    args = parser.parse_args()
    bench_logins(args.rounds, args.clients, args.tree.resolve(), not args.no_session)


if __name__ == "__main__":
    main()
