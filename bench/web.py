"""The patient view in a real headless Chromium, on a real-time session of the demo patient (exp3, 200 Hz), as
the clinician's session screen (the live traces beside the map): frames drawn per second, the time to draw a
frame (the map), the intervals between frames, the traces' redraw time, and the latency from the control
process to the screen (a message's wall_ns, stamped when it leaves the control process, to the first frame that
shows it; one clock, one machine). Then the same with the 3D view (viser, software WebGL here) open beside it.
Starts its own server.

    .venv/bin/python -m bench.web [--seconds 10]

Needs /usr/bin/chromium (or $CUFFGUARD_CHROMIUM). Target (MISSION): 30 frames per second or more.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.server import PASSWORD, login, start_server

CHROMIUM = Path(os.environ.get("CUFFGUARD_CHROMIUM", "/usr/bin/chromium"))
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic",
         "--no-first-run", "--disable-component-update", "--disable-sync"]  # fmt: skip


class SessionEnded(RuntimeError):
    """The real-time session ended during a measurement (on a shared machine: deadline misses, the safe state)."""


def _measure(page: Any, seconds: float) -> dict[str, float]:
    page.evaluate("const v = window.cuffguardView; v.drawMs.length = 0; v.latencyMs.length = 0; v.frameMs.length = 0")
    before = page.evaluate("({f: window.cuffguardView.frames, m: window.cuffguardView.messages})")
    t0 = time.monotonic()
    time.sleep(seconds)
    after = page.evaluate(
        "({f: window.cuffguardView.frames, m: window.cuffguardView.messages,"
        " d: window.cuffguardView.drawMs.slice(), l: window.cuffguardView.latencyMs.slice(),"
        " i: window.cuffguardView.frameMs.slice(),"
        " r: (window.cuffguardView.traces || {redrawMs: []}).redrawMs.slice()})"
    )
    wall = time.monotonic() - t0
    draw, latency, interval = np.array(after["d"]), np.array(after["l"]), np.array(after["i"])
    if page.evaluate("window.cuffguardView.ended || window.cuffguardView.state === 'holding'"):  # the safe state
        raise SessionEnded(page.locator("#banner").inner_text())
    if not len(draw) or not len(latency):
        state = page.evaluate("({...window.cuffguardView, drawMs: null, latencyMs: null})")
        raise RuntimeError(f"nothing drawn or no new message in {seconds:g} s: {state}")
    return {
        "fps": (after["f"] - before["f"]) / wall,
        "messages_s": (after["m"] - before["m"]) / wall,
        "draw_median_ms": float(np.median(draw)),
        "draw_p95_ms": float(np.percentile(draw, 95)),
        "frame_p95_ms": float(np.percentile(interval, 95)),
        "frame_max_ms": float(np.max(interval)),
        # the clinician's live traces (web/traces.js), redrawn at most 4 times a second: the time of one redraw
        "traces_redraw_median_ms": float(np.median(after["r"])) if after["r"] else float("nan"),
        "latency_median_ms": float(np.median(latency)),
        "latency_p95_ms": float(np.percentile(latency, 95)),
    }


def _median(rs: list[dict[str, float]]) -> dict[str, float]:
    return {k: float(np.median([r[k] for r in rs])) for k in rs[0]}


def _line(label: str, r: dict[str, float]) -> str:
    return (
        f"  {label:52s} {r['fps']:5.1f} frames/s ({r['messages_s']:.0f} messages/s); draw median "
        f"{r['draw_median_ms']:.2f} ms, p95 {r['draw_p95_ms']:.2f} ms; frame interval p95 {r['frame_p95_ms']:.1f} ms,"
        f" max {r['frame_max_ms']:.0f} ms; traces' redraw median {r['traces_redraw_median_ms']:.2f} ms;"
        " control process -> screen median "
        f"{r['latency_median_ms']:.1f} ms, p95 {r['latency_p95_ms']:.1f} ms"
    )


def bench_web(seconds: float = 10.0, runs: int = 3) -> None:
    if not CHROMIUM.is_file():
        print(f"\n== patient view: skipped (no Chromium at {CHROMIUM}; apt-get install chromium)")
        return
    from playwright.sync_api import sync_playwright

    print(f"\n== patient view in headless Chromium, {runs} x {seconds:g} s (target >= 30 frames/s)")
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        proc, url = start_server(Path(tmp) / "data")
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=FLAGS)
        try:
            api, _ = login(url)
            results: dict[str, list[dict[str, float]]] = {}
            patient = ("bench-patient", "a-long-patient-password")
            api.post("/api/users", json={"username": patient[0], "password": patient[1], "role": "patient",
                                         "patient_id": 1})  # fmt: skip
            clinician = ("clinician", PASSWORD)
            conditions = (
                ("2D view, the patient's (no traces)", False, patient),
                ("2D view, the clinician's (traces)", False, clinician),
                ("2D view, 3D view open", True, clinician),
            )
            for label, with_3d, account in conditions:
                for _ in range(3):  # a real-time session that a stall ends in the safe state: another try
                    try:
                        results[label] = _condition(api, browser, url, runs, seconds, with_3d, account)
                        print(_line(f"{label} (median of runs)", _median(results[label])), flush=True)
                        break
                    except SessionEnded as exc:
                        print(f"  ({label}: the session ended early, {exc}; again)")
                else:
                    raise RuntimeError(f"{label}: three sessions ended early; the machine is too loaded")
        finally:
            browser.close()
            proc.terminate()
            proc.wait(timeout=20)

    a, c = _median(results[conditions[0][0]]), _median(results[conditions[1][0]])
    b = _median(results[conditions[2][0]])
    print(f"  frames/s the patient's / the clinician's with traces: {a['fps'] / max(c['fps'], 1e-9):.2f}x")
    print(f"  frames/s the clinician's 2D alone / with the 3D view: {c['fps'] / max(b['fps'], 1e-9):.2f}x")


def _condition(
    api: Any, browser: Any, url: str, runs: int, seconds: float, with_3d: bool, account: tuple[str, str]
) -> list[dict[str, float]]:
    """`runs` measurements on a fresh real-time session in a fresh page, logged in as `account` (username,
    password; a clinician's page has the live traces, a patient's not), the 3D view open or not."""
    body = {"patient_id": 1, "scenario": "exp3", "realtime": True, "duration_s": runs * seconds + 30, "rate_hz": 200}
    sid = api.post("/api/sessions", json=body).json()["id"]
    api.post(f"/api/sessions/{sid}/start").raise_for_status()
    page = browser.new_page(viewport={"width": 1280, "height": 900}, bypass_csp=True)  # wait_for_function evaluates
    try:
        page.goto(f"{url}/patient/{sid}")
        page.fill("#username", account[0])
        page.fill("#password", account[1])
        page.click("button[type=submit]")
        page.wait_for_function("window.cuffguardView && window.cuffguardView.messages > 50", timeout=30000)
        if with_3d:
            page.get_by_role("button", name="Show the 3D view").click()
            page.frame_locator("#frame3d").locator("canvas").first.wait_for(timeout=30000)
            time.sleep(2.0)
        return [_measure(page, seconds) for _ in range(runs)]
    finally:
        page.close()
        api.post(f"/api/sessions/{sid}/stop")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and api.get(f"/api/sessions/{sid}").json()["status"] in (
            "running",
            "stopping",
        ):
            time.sleep(0.2)


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.web", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="seconds per measurement")
    parser.add_argument("--runs", type=int, default=3, help="measurements per condition")
    args = parser.parse_args()
    bench_web(args.seconds, args.runs)


if __name__ == "__main__":
    main()
