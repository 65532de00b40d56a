"""Screenshots of what the clinic sees, written on every test run to artifacts/screenshots/ (git-ignored; the
README names it; CI keeps them there): the dashboard with the demo patient open, the clinician's session screen
of a running session (controls and live traces), the patient's screen of the same session, and a session
report. Each is checked for what must be on it before it is written, so a screenshot of an error page fails."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from api_server import ADMIN_PASSWORD, ServerProcess, running_session
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)
from test_web_traces import uplot  # noqa: F401  (a fixture)

from app.core.paths import REPO_ROOT

pytest_plugins = ("conftest_api",)
SHOTS = REPO_ROOT / "artifacts" / "screenshots"
PATIENT = ("screens-patient", "a-long-patient-pw")


@pytest.fixture
def page(chromium: Any, uplot: None) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium, timeout_ms=120000) as p:  # a loaded machine: generous, never a fixed sleep
        yield p


def shot(what: Any, name: str, full_page: bool = False) -> None:
    """A screenshot of `what` (a Playwright page, or a locator: that element only) as SHOTS/name.png."""
    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"{name}.png"
    what.screenshot(path=str(path), **({"full_page": True} if full_page else {}))
    assert path.stat().st_size > 10_000, path  # a picture, not an empty page


def test_screenshots_of_the_dashboard_session_screen_patient_screen_and_a_report(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    made = api.post("/api/users", json={"username": PATIENT[0], "password": PATIENT[1], "role": "patient",
                                        "patient_id": 1})  # fmt: skip
    assert made.status_code in (201, 409), made.text
    with running_session(api) as sid:
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        page.page.locator("#controls #stop").wait_for(state="visible")
        # a few seconds of traces (a loaded machine simulates slower than real time)
        page.page.wait_for_function("(window.cuffguardView.traces || {}).points > 12", timeout=120000)
        shot(page.page, "session-screen")
        with open_page(page.context.browser, timeout_ms=120000) as patient:
            patient.page.goto(f"{server.url}/patient/{sid}")
            patient.login(*PATIENT)
            patient.page.wait_for_function("window.cuffguardView && window.cuffguardView.messages > 20", timeout=120000)
            assert patient.page.locator("#controls").is_hidden() and patient.page.locator("#traces").is_hidden()
            shot(patient.page, "patient-screen")
    page.page.goto(f"{server.url}/?patient=1")
    page.page.wait_for_selector("#patient-title:text('(patient 1)')")
    page.page.wait_for_function("document.getElementById('zones-image').naturalWidth > 100")
    page.page.wait_for_selector(f"#sessions tr[data-session='{sid}'] >> text=Report")
    shot(page.page, "dashboard", full_page=True)
    with page.context.expect_page() as tab:
        page.page.locator(f"#sessions tr[data-session='{sid}']").get_by_role("button", name="Report").click()
    report = tab.value
    report.wait_for_selector("h1:has-text('session report')", timeout=120000)
    report.wait_for_load_state("load")
    shot(report, "report", full_page=True)
    assert page.external == [], page.external
