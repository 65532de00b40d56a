"""The dashboard's section links: a clinician reaches each part of a long page (patients, the open patient's
threshold to progress, accounts, audit) from the header that stays in view, the heading landing below that
header, and sees only links to the sections they have (no Accounts without the admin right, none for a patient
account). In headless Chromium against a real server (tests/api_server.py, tests/browser.py)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from api_server import ADMIN_PASSWORD, ServerProcess, login
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)

SHOTS = Path(__file__).resolve().parents[1] / "artifacts" / "screenshots"
PASSWORD = "a long enough pass phrase"
HEADER_LINKS = ["Patients", "This patient", "Accounts", "Audit trail"]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    proc = ServerProcess(tmp_path_factory.mktemp("navigation-data")).start()
    yield proc
    proc.stop()


@pytest.fixture(scope="module")
def api(server: ServerProcess) -> Iterator[httpx.Client]:
    with login(server.url) as client:
        yield client


@pytest.fixture
def page(chromium: Any) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium, timeout_ms=60000) as p:  # a loaded machine: generous, never a fixed sleep
        yield p


def _visible_links(page: Page, nav: str) -> list[str]:
    return [a.inner_text() for a in page.page.locator(f"{nav} a").all() if a.is_visible()]


def _lands_below_the_header(page: Page, heading: str) -> None:
    """The heading, jumped to, is in the window and not under the header, which is still at the top."""
    p = page.page
    p.wait_for_function("([h]) => { const r = document.querySelector(h).getBoundingClientRect();"
                        " return r.top >= 0 && r.top < window.innerHeight / 2; }", arg=[heading])  # fmt: skip
    header = p.locator("#dashboard-header").bounding_box()
    box = p.locator(heading).bounding_box()
    assert header is not None and box is not None
    assert header["y"] == pytest.approx(0, abs=1), "the header scrolled away"
    assert box["y"] >= header["y"] + header["height"] - 1, (heading, box, header)


def test_an_admin_jumps_to_every_section_from_links_that_stay_in_view(page: Page, server: ServerProcess) -> None:
    p = page.page
    p.set_viewport_size({"width": 1280, "height": 800})
    p.goto(f"{server.url}/?patient=1")
    page.login("clinician", ADMIN_PASSWORD)
    p.wait_for_selector("#patient-title:not(:empty)")
    p.wait_for_selector("#accounts-heading", state="visible")
    assert _visible_links(page, "#dashboard-nav") == HEADER_LINKS
    jump = "nav.jump"
    assert _visible_links(page, jump) == [
        "Threshold", "Zone preview", "Strain maps", "Registration", "Therapy plans", "New session", "Sessions",
        "Progress",
    ]  # fmt: skip
    assert p.evaluate("document.documentElement.scrollHeight") > 3 * 800  # a long page: why the links are there
    SHOTS.mkdir(parents=True, exist_ok=True)
    p.locator("#patient-title").scroll_into_view_if_needed()
    p.screenshot(path=str(SHOTS / "dashboard-patient-sections.png"))
    for name, heading in (("Progress", "#progress-heading"), ("Therapy plans", "#plans-heading")):
        p.locator(jump).get_by_role("link", name=name).click()
        _lands_below_the_header(page, heading)
    p.locator("#dashboard-nav").get_by_role("link", name="Audit trail").click()
    _lands_below_the_header(page, "#audit-heading")
    p.screenshot(path=str(SHOTS / "dashboard-navigation.png"))
    p.locator("#dashboard-nav").get_by_role("link", name="Patients").click()
    _lands_below_the_header(page, "#patients-heading")


def test_links_lead_only_to_sections_the_account_has(page: Page, server: ServerProcess, api: httpx.Client) -> None:
    clinician = {"username": "nav-clin", "password": PASSWORD, "role": "clinician"}
    assert api.post("/api/users", json=clinician).status_code == 201
    patient = {"username": "nav-patient", "password": PASSWORD, "role": "patient", "patient_id": 1}
    assert api.post("/api/users", json=patient).status_code == 201
    p = page.page
    p.goto(f"{server.url}/")
    page.login("nav-clin", PASSWORD)
    p.wait_for_selector("#patient-title:not(:empty)")
    assert _visible_links(page, "#dashboard-nav") == ["Patients", "This patient"]  # no admin right

    p.evaluate("sessionStorage.clear()")
    p.goto(f"{server.url}/")
    page.login("nav-patient", PASSWORD)
    p.wait_for_selector("#for-patients", state="visible")
    assert not p.locator("#dashboard-nav").is_visible()  # a patient's page has no clinician sections
