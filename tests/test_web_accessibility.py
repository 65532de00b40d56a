"""Every page passes an automated accessibility check (axe-core) with no serious or critical violation: the login
form, the clinician's dashboard with a patient open, and the patient view of a running session."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from accessibility import axe_source, inject, serious_violations  # noqa: F401  (a fixture)
from api_server import ADMIN_PASSWORD, ServerProcess
from browser import Page, chromium  # noqa: F401  (a fixture)
from test_api_sessions import wait_status

pytest_plugins = ("conftest_api",)
ENDED = ("finished", "failed", "safe_state")
BUSY = {"patient_id": 1, "scenario": "exp3", "realtime": False, "duration_s": 3600.0, "rate_hz": 200.0}


@pytest.fixture
def page(chromium: Any, axe_source: str) -> Iterator[Page]:  # noqa: F811
    p = Page(chromium)
    inject(p.page, axe_source)
    yield p
    p.close()


def test_the_login_form_is_accessible(page: Page, server: ServerProcess) -> None:
    page.page.goto(f"{server.url}/")
    page.page.wait_for_selector("#login form")
    assert serious_violations(page.page) == []


def test_the_dashboard_is_accessible(page: Page, server: ServerProcess) -> None:
    page.page.goto(f"{server.url}/?patient=1")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patient-title:text('Demo Patient')")
    page.page.wait_for_function("document.getElementById('zones-image').naturalWidth > 100", timeout=20000)
    for details in page.page.locator("details").all():  # the folded forms too
        details.evaluate("d => (d.open = true)")
    assert serious_violations(page.page) == []


def test_the_patient_view_is_accessible(page: Page, server: ServerProcess, api: httpx.Client) -> None:
    sid = api.post("/api/sessions", json=BUSY).json()["id"]
    assert api.post(f"/api/sessions/{sid}/start").status_code == 200
    try:
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        page.page.wait_for_function("window.cuffguardView && window.cuffguardView.messages > 5", timeout=20000)
        assert serious_violations(page.page) == []
    finally:
        api.post(f"/api/sessions/{sid}/stop")
        wait_status(api, sid, ENDED)


def test_buttons_of_table_rows_have_names_of_their_own(page: Page, server: ServerProcess) -> None:
    page.page.goto(f"{server.url}/?patient=1")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patient-title:text('Demo Patient')")
    page.page.wait_for_selector("#maps tbody tr")
    names = page.page.eval_on_selector_all(
        "table button", "bs => bs.map(b => b.getAttribute('aria-label') || b.textContent)"
    )
    assert names and len(names) == len(set(names)), names
    assert any(n.startswith("Open patient 1") for n in names)
