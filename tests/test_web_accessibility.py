"""Every page passes an automated accessibility check (axe-core) with no serious or critical violation: the login
form, the clinician's dashboard with a patient open, and the patient view of a running session."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from accessibility import axe_source, inject, serious_violations  # noqa: F401  (a fixture)
from api_server import ADMIN_PASSWORD, ServerProcess, running_session
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)

pytest_plugins = ("conftest_api",)


@pytest.fixture
def page(chromium: Any, axe_source: str) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium) as p:
        inject(p.page, axe_source)
        yield p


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
    with running_session(api) as sid:
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        page.page.wait_for_function("window.cuffguardView && window.cuffguardView.messages > 5", timeout=20000)
        assert serious_violations(page.page) == []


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
