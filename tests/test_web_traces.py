"""The clinician's live traces on the session screen (web/traces.js, uPlot from the npm registry), in a real
headless Chromium under the server's Content-Security-Policy: each tendon's strain against its threshold and the
guidance torque of a running session, drawn and told in words; a threshold change shows; a patient gets no
traces (and never loads the chart library); the screen with the traces passes the accessibility check."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from accessibility import axe_source, inject, serious_violations  # noqa: F401  (a fixture)
from api_server import ADMIN_PASSWORD, ServerProcess, running_session
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)
from test_web_csp import RECORD, violations, wait_until

from app.core.paths import REPO_ROOT, web_libs_dir

pytest_plugins = ("conftest_api",)
TENDON_COLOURS = ([0x56, 0xB4, 0xE9], [0xE6, 0x9F, 0x00], [0x2F, 0xD3, 0x9B], [0xCC, 0x79, 0xA7])  # web/traces.js


@pytest.fixture(scope="module")
def uplot() -> None:
    """uPlot in .cache/web-libs, as scripts/setup.sh installs it (here too when the tests run without it)."""
    if not (web_libs_dir() / "node_modules" / "uplot" / "dist" / "uPlot.esm.js").is_file():
        subprocess.run(["bash", "-c", "set -euo pipefail; source scripts/web_libs.sh"], cwd=REPO_ROOT, timeout=600)
    assert (web_libs_dir() / "node_modules" / "uplot" / "dist" / "uPlot.esm.js").is_file(), "npm install uplot failed"


@pytest.fixture
def page(chromium: Any, axe_source: str, uplot: None) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium, enforce_csp=True, init_scripts=(RECORD,)) as p:
        inject(p.page, axe_source)
        yield p


@pytest.fixture
def running(api: httpx.Client) -> Iterator[int]:
    """api_server.BUSY, running: exp3 meets a zone near 1.8 s of session time."""
    with running_session(api) as sid:
        yield sid


def colours_drawn(page: Page, selector: str) -> list[list[int]]:
    """The distinct opaque colours (RGB) on a chart's canvas."""
    return list(
        page.page.evaluate(
            """(sel) => { const c = document.querySelector(sel + ' canvas');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; const seen = new Set();
            for (let i = 0; i < d.length; i += 4) if (d[i + 3] === 255) seen.add([d[i], d[i + 1], d[i + 2]].join(','));
            return [...seen].map((s) => s.split(',').map(Number)); }""",
            selector,
        )
    )


def rows_of(page: Page, selector: str, rgb: list[int]) -> list[int]:
    """The canvas rows (device pixels) where a chart has pixels of exactly `rgb`."""
    return list(
        page.page.evaluate(
            """([sel, rgb]) => { const c = document.querySelector(sel + ' canvas');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; const rows = new Set();
            for (let i = 0; i < d.length; i += 4)
              if (d[i] === rgb[0] && d[i + 1] === rgb[1] && d[i + 2] === rgb[2] && d[i + 3] === 255)
                rows.add(Math.floor(i / 4 / c.width));
            return [...rows]; }""",
            [selector, rgb],
        )
    )


def test_the_session_screen_traces_each_tendons_strain_its_threshold_and_the_guidance_torque(
    page: Page, server: ServerProcess, api: httpx.Client, running: int
) -> None:
    page.page.goto(f"{server.url}/patient/{running}")
    page.login("clinician", ADMIN_PASSWORD)
    # guided at least once (exp3 meets a zone) and a few redraws since: the last minute holds both
    wait_until(page, "window.cuffguardView.traces && window.cuffguardView.traces.torqueMax > 1", 90)
    wait_until(page, "window.cuffguardView.traces.points > 20 && window.cuffguardView.traces.redraws > 3", 60)
    state = page.page.evaluate("({...window.cuffguardView.traces, charts: null, redrawMs: null})")
    assert state["error"] is None and state["series"] == [
        "supraspinatus, %", "infraspinatus, %", "subscapularis, %", "teres minor, %", "threshold, %",
        "supraspinatus threshold, %", "infraspinatus threshold, %", "subscapularis threshold, %",
        "teres minor threshold, %",
    ]  # fmt: skip
    # each tendon's line is drawn in its colour, and the threshold as a white line at 2.4 %
    drawn = colours_drawn(page, "#trace-strain")
    for rgb in TENDON_COLOURS:
        assert rgb in drawn, (rgb, len(drawn))
    white = rows_of(page, "#trace-strain", [255, 255, 255])
    y = page.page.evaluate("window.cuffguardView.traces.charts.strain.valToPos(2.4, 'y', true)")
    assert white and min(abs(r - y) for r in white) <= 3, (y, sorted(white)[:10])
    assert [0xF0, 0xE4, 0x42] in colours_drawn(page, "#trace-torque")  # the guidance torque's line
    # the same in words beside the charts
    key = page.page.locator("#traces-key").inner_text()
    assert "supraspinatus " in key and "teres minor " in key and "threshold 2.4 % (all tendons)" in key, key
    assert "guidance torque " in key and "Nm" in key, key
    # a threshold change reaches the control process, and its traces show the threshold it applies
    body = {"overall_percent": 3.0, "per_tendon_percent": {}}
    assert api.put(f"/api/sessions/{running}/threshold", json=body).status_code == 200
    wait_until(page, "document.getElementById('traces-key').innerText.includes('threshold 3 % (all tendons)')", 120)
    assert serious_violations(page.page) == []
    found = violations(page)
    assert found == [] and page.external == [] and page.errors == [], (found, page.external, page.errors)


def test_a_patient_sees_no_traces_and_never_loads_the_chart_library(
    page: Page, server: ServerProcess, api: httpx.Client, running: int
) -> None:
    made = api.post("/api/users", json={"username": "traces-patient", "password": "a-long-patient-pw",
                                        "role": "patient", "patient_id": 1})  # fmt: skip
    assert made.status_code in (201, 409), made.text
    requested: list[str] = []
    page.page.on("request", lambda r: requested.append(r.url))
    page.page.goto(f"{server.url}/patient/{running}")
    page.login("traces-patient", "a-long-patient-pw")
    wait_until(page, "window.cuffguardView.messages > 50")
    assert page.page.locator("#traces").is_hidden()
    assert not [u for u in requested if "/web-libs/" in u], requested
    assert violations(page) == [] and page.errors == []


def test_the_chart_library_is_served_from_the_npm_install_never_from_the_repository(server: ServerProcess) -> None:
    assert not list((REPO_ROOT / "web").rglob("uPlot*")), "uPlot is installed at setup, never copied into web/"
    answer = httpx.get(f"{server.url}/web-libs/uplot/uPlot.esm.js")
    assert answer.status_code == 200 and "javascript" in answer.headers["content-type"]
    assert "script-src 'self'" in answer.headers["content-security-policy"]
    assert httpx.get(f"{server.url}/web-libs/uplot/../package.json").status_code == 404  # its dist/ only
    assert httpx.get(f"{server.url}/web-libs/other/x.js").status_code == 404


def test_a_library_not_installed_answers_404_saying_how_to_install_it(tmp_path: Path) -> None:
    from starlette.applications import Starlette
    from starlette.routing import Mount
    from starlette.testclient import TestClient

    from app.api.routes import web_libs

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CUFFGUARD_WEB_LIBS", str(tmp_path))
        app = Starlette(routes=[Mount(path, files) for path, files in web_libs.mounts()])
        answer = TestClient(app).get("/web-libs/uplot/uPlot.esm.js")
    assert answer.status_code == 404 and "scripts/setup.sh" in answer.json()["detail"]
