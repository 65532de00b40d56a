"""The patient list and the patient's own page in a real headless Chromium against a real server (issue 13,
sections 4 and 5): the search finds by name and record number, the sort orders, the filters (archived, the
responsible clinician) apply, all from the keyboard; a patient is archived (after a confirmation) and restored
in the browser; the profile's identifiers are entered and shown; a patient's account lands on the list of its own
sessions and sees no other patient's. axe-core checks both pages. CUFFGUARD_SCREENSHOTS=DIR: screenshots there."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from accessibility import axe_source, inject, serious_violations  # noqa: F401  (a fixture)
from api_server import ADMIN_PASSWORD, DEMO_MAPS, ServerProcess
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)
from test_api_patient_profile import PASSWORD, account, create, unique
from test_api_sessions import wait_status

pytest_plugins = ("conftest_api",)
ENDED = ("finished", "failed", "safe_state")
QUICK = {"scenario": "exp3", "realtime": False, "duration_s": 0.5, "rate_hz": 200.0}


@pytest.fixture
def page(chromium: Any, axe_source: str) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium) as p:
        inject(p.page, axe_source)
        yield p


def screenshot(page: Page, name: str) -> None:
    folder = os.environ.get("CUFFGUARD_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        page.page.screenshot(path=str(Path(folder) / name), full_page=False)


def dashboard(page: Page, server: ServerProcess, query: str = "") -> None:
    page.page.goto(f"{server.url}/{query}")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patients tbody tr")


def listed_names(page: Page) -> list[str]:
    return page.page.locator("#patients tbody td .name").all_inner_texts()


def wait_listed(page: Page, names: list[str]) -> None:
    """Until the list shows exactly `names`, in this order."""
    page.page.wait_for_function(
        "names => [...document.querySelectorAll('#patients tbody td .name')].map(n => n.textContent).join('|')"
        " === names.join('|')",
        arg=names,
        timeout=15000,
    )


def test_the_search_finds_the_sort_orders_and_the_filters_apply_from_the_keyboard(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    tag = unique("Web")
    mine = account(api, "clinician")
    anna = create(api, name=f"Anna {tag}", surgery_date="2026-09-01", record_number=unique("K-"), diagnosis="tear")
    bert = create(api, name=f"bert {tag}", surgery_date="2026-03-15", responsible_clinician_id=mine["id"])
    carl = create(api, name=f"Carl {tag}")
    dashboard(page, server)

    # the keyboard: the search box first, then sort, clinician and "show archived" in tab order
    search = page.page.locator("#patient-filter [name=search]")
    search.focus()
    page.page.keyboard.type(tag)
    wait_listed(page, [anna["name"], bert["name"], carl["name"]])
    assert "3 patients found" in page.page.locator("#patients-count").inner_text()
    row = page.page.locator(f"#patients tr[data-patient='{anna['id']}']").inner_text()
    assert anna["record_number"] in row and "2026-09-01" in row and "tear" in row
    screenshot(page, "patient-list.png")

    page.page.keyboard.press("Tab")
    assert page.page.evaluate("document.activeElement.name") == "sort"
    page.page.locator("#patient-filter [name=sort]").select_option("-surgery_date")
    wait_listed(page, [anna["name"], bert["name"], carl["name"]])  # no surgery date: last
    page.page.locator("#patient-filter [name=sort]").select_option("name")
    wait_listed(page, [anna["name"], bert["name"], carl["name"]])  # without case: "bert" between A and C
    page.page.locator("#patient-filter [name=sort]").select_option("-name")
    wait_listed(page, [carl["name"], bert["name"], anna["name"]])
    page.page.locator("#patient-filter [name=sort]").select_option("surgery_date")
    wait_listed(page, [bert["name"], anna["name"], carl["name"]])

    # the responsible clinician's patients only
    page.page.keyboard.press("Tab")
    assert page.page.evaluate("document.activeElement.name") == "clinician_id"
    page.page.locator("#patient-filter [name=clinician_id]").select_option(label=mine["username"])
    wait_listed(page, [bert["name"]])
    page.page.locator("#patient-filter [name=clinician_id]").select_option("")

    # by record number, any case; Enter searches at once
    search.fill("")
    search.focus()
    page.page.keyboard.type(anna["record_number"].lower())
    page.page.keyboard.press("Enter")
    wait_listed(page, [anna["name"]])
    search.fill("no such patient anywhere")
    page.page.wait_for_selector("#patients-count:text('No patient matches the search.')")
    assert listed_names(page) == []
    # the view is kept in the address: a reload shows the same
    search.fill(tag)
    wait_listed(page, [bert["name"], anna["name"], carl["name"]])
    assert "sort=surgery_date" in page.page.url and "search=" in page.page.url
    page.page.reload()
    wait_listed(page, [bert["name"], anna["name"], carl["name"]])
    assert page.page.locator("#patient-filter [name=sort]").input_value() == "surgery_date"
    assert serious_violations(page.page) == []
    assert page.external == [] and page.errors == []


def test_a_patient_is_archived_after_asking_and_restored_in_the_browser(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    tag = unique("Arch")
    made = create(api, name=f"Archie {tag}")
    dashboard(page, server, f"?patient={made['id']}&search={tag}")
    page.page.wait_for_selector(f"#patient-title:text('(patient {made['id']})')")
    wait_listed(page, [made["name"]])

    page.page.once("dialog", lambda d: d.dismiss())
    page.page.locator("#archive-patient").click()
    page.page.wait_for_timeout(300)
    assert api.get(f"/api/patients/{made['id']}").json()["archived"] is False  # dismissed: nothing changed

    page.page.once("dialog", lambda d: d.accept())
    page.page.locator("#archive-patient").click()
    page.page.wait_for_selector("#archived-note:not([hidden])")
    assert api.get(f"/api/patients/{made['id']}").json()["archived"] is True
    assert page.page.locator("#session-form button[type=submit]").is_disabled()  # no session for it
    assert page.page.locator("#restore-patient").is_visible() and page.page.locator("#archive-patient").is_hidden()
    wait_listed(page, [])  # hidden from the list by default
    # shown again with the filter, toggled with the keyboard (Space on the checkbox)
    page.page.locator("#patient-filter [name=archived]").focus()
    page.page.keyboard.press("Space")
    wait_listed(page, [made["name"]])
    assert "archived" in page.page.locator(f"#patients tr[data-patient='{made['id']}']").inner_text()

    page.page.locator("#restore-patient").click()
    page.page.wait_for_selector("#archived-note[hidden]", state="attached")
    assert api.get(f"/api/patients/{made['id']}").json()["archived"] is False
    assert page.page.locator("#session-form button[type=submit]").is_enabled()
    page.page.locator("#patient-filter [name=archived]").uncheck()
    wait_listed(page, [made["name"]])
    # (the zone preview's 404s in the console, each time the page opens: the patient has no strain maps)
    assert page.external == [] and [e for e in page.errors if "404 (Not Found)" not in e] == []


def test_the_identifiers_are_entered_in_the_profile_form(page: Page, server: ServerProcess, api: httpx.Client) -> None:
    made = create(api, name=unique("Ident "))
    mine = account(api, "clinician")
    dashboard(page, server, f"?patient={made['id']}")
    page.page.wait_for_selector(f"#patient-title:text('(patient {made['id']})')")
    page.page.locator("#edit-patient summary").click()
    form = page.page.locator("#edit-form")
    number = unique("WEB-")
    form.locator("[name=record_number]").fill(f" {number} ")
    form.locator("[name=date_of_birth]").fill("1958-07-14")
    form.locator("[name=surgery_date]").fill("2026-10-20")
    form.locator("[name=responsible_clinician_id]").select_option(label=mine["username"])
    form.locator("[name=diagnosis]").fill("supraspinatus tear, repaired")
    form.locator("button[type=submit]").click()
    page.page.wait_for_selector(f"#patient-identity:has-text('record number {number}')")
    stored = api.get(f"/api/patients/{made['id']}").json()
    assert stored["record_number"] == number and stored["date_of_birth"] == "1958-07-14"
    assert stored["surgery_date"] == "2026-10-20" and stored["responsible_clinician_id"] == mine["id"]
    identity = page.page.locator("#patient-identity").inner_text()
    assert f"responsible clinician {mine['username']}" in identity and "surgery 2026-10-20" in identity

    # a surgery before the birth: refused, the field named in the clinician's words, nothing stored
    form.locator("[name=surgery_date]").fill("1950-01-01")
    form.locator("button[type=submit]").click()
    page.page.wait_for_selector("#edit-form .error:has-text('before the date of birth')")
    assert "surgery" in form.locator(".error").inner_text()
    assert api.get(f"/api/patients/{made['id']}").json()["surgery_date"] == "2026-10-20"
    page.errors.clear()  # the 422 in the console: expected
    assert page.external == []


def test_a_patient_lands_on_its_own_sessions_and_sees_no_other_patients(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    tag = unique("Home")
    own = create(api, name=f"Olga {tag}", threshold={"overall_percent": 2.4})
    other = create(api, name=f"Otto {tag}", threshold={"overall_percent": 2.4})
    for p in (own, other):
        with open(DEMO_MAPS, "rb") as f:
            assert api.post(f"/api/patients/{p['id']}/maps", files={"file": ("demo.npz", f)}).status_code == 201
    ran = api.post("/api/sessions", json=QUICK | {"patient_id": own["id"]}).json()["id"]
    assert api.post(f"/api/sessions/{ran}/start").status_code == 200
    waiting = api.post("/api/sessions", json=QUICK | {"patient_id": own["id"]}).json()["id"]
    others = api.post("/api/sessions", json=QUICK | {"patient_id": other["id"]}).json()["id"]
    wait_status(api, ran, ENDED, timeout_s=90)
    user = account(api, "patient", own["id"])

    page.page.goto(f"{server.url}/")
    page.login(user["username"], PASSWORD)
    page.page.wait_for_selector(f"#patient-greeting:text('Hello, {own['name']}')")
    page.page.wait_for_selector("#own-sessions tbody tr")
    shown = page.page.eval_on_selector_all("#own-sessions tbody tr", "rows => rows.map(r => Number(r.dataset.session))")
    assert shown == [waiting, ran]  # its own, newest first
    assert others not in shown
    text = page.page.locator("body").inner_text()
    assert other["name"] not in text and "Otto" not in text
    assert page.page.locator("#clinician").is_hidden()
    done = page.page.locator(f"#own-sessions tr[data-session='{ran}']").inner_text()
    assert "finished" in done or "ended early" in done
    assert "not started yet" in page.page.locator(f"#own-sessions tr[data-session='{waiting}']").inner_text()
    link = page.page.locator(f"#own-sessions tr[data-session='{ran}'] a")
    assert link.get_attribute("href") == f"/patient/{ran}"
    screenshot(page, "patient-home.png")
    assert serious_violations(page.page) == []
    assert page.external == [] and page.errors == []
    # and the API behind it: the other patient's sessions are refused
    token = page.page.evaluate("sessionStorage.getItem('cuffguard.token')")
    headers = {"Authorization": f"Bearer {token}"}
    refused = httpx.get(f"{server.url}/api/sessions", params={"patient_id": other["id"]}, headers=headers)
    assert refused.status_code == 403
