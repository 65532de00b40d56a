"""Therapy plans in the dashboard, in a real headless Chromium against a real server: a plan made in the patient's
plans panel, a session started from it in one click that runs with the plan's threshold (as the control process
applies it, in the live telemetry), editing and a delete that asks first, and the panel's accessibility (axe)."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from accessibility import axe_source, inject, serious_violations  # noqa: F401  (a fixture)
from api_server import ADMIN_PASSWORD, ServerProcess
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)
from test_api_sessions import live_url, token_of, wait_status
from websockets.sync.client import connect

from app.core.paths import REPO_ROOT

pytest_plugins = ("conftest_api",)
SHOTS = REPO_ROOT / "artifacts" / "screenshots"
ENDED = ("finished", "failed", "safe_state")


@pytest.fixture
def page(chromium: Any, axe_source: str) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium) as p:
        inject(p.page, axe_source)
        yield p


@pytest.fixture
def treated(api: httpx.Client, patient_with_maps: tuple[dict, dict]) -> dict[str, Any]:
    """A fresh patient with the demo maps and a threshold of 2.4 % (without one the zone preview is a 422)."""
    record, _ = patient_with_maps
    assert api.put(f"/api/patients/{record['id']}/threshold", json={"overall_percent": 2.4}).status_code == 200
    return record


def open_dashboard(page: Page, server: ServerProcess, patient_id: int) -> None:
    page.page.goto(f"{server.url}/?patient={patient_id}")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector(f"#patient-title:text('(patient {patient_id})')")


def new_plan_in_the_form(page: Page, name: str, threshold: str) -> None:
    """Fill the New plan form as a clinician does: this patient's, free mode, one threshold, 1 h; save it."""
    page.page.locator("#plan-editor summary").click()
    form = page.page.locator("#plan-form")
    form.get_by_label("Name").fill(name)
    form.get_by_label("Exercise mode").select_option("free")
    form.get_by_label("Duration, s").fill("3600")
    form.get_by_label("Threshold, %").fill(threshold)
    form.get_by_role("button", name="Save the plan").click()
    page.page.wait_for_selector(f"#plans-table tbody tr:has-text('{name}')")


def test_a_session_starts_from_a_plan_in_one_click(
    page: Page, server: ServerProcess, api: httpx.Client, treated: dict[str, Any]
) -> None:
    patient = treated
    open_dashboard(page, server, patient["id"])
    new_plan_in_the_form(page, "Free, 3.1 %", "3.1")  # the patient's own threshold is 2.4 %
    plan = next(
        p for p in api.get("/api/plans", params={"patient_id": patient["id"]}).json() if p["name"] == "Free, 3.1 %"
    )
    assert plan["patient_id"] == patient["id"] and plan["threshold"]["overall_percent"] == 3.1
    page.page.locator("#session-form [name=realtime]").uncheck()  # as fast as it goes: no deadlines under load
    sid = None
    try:
        page.page.get_by_role("button", name=f"Start session plan {plan['id']}, Free, 3.1 %").click()
        page.page.wait_for_url(re.compile(r"/patient/\d+$"), timeout=30000)
        sid = int(page.page.url.rsplit("/", 1)[1])
        session = wait_status(api, sid, ("running", *ENDED), timeout_s=120)
        assert session["status"] == "running", session
        assert session["plan"]["plan_id"] == plan["id"] and session["plan"]["name"] == "Free, 3.1 %"
        assert session["threshold"]["overall_percent"] == 3.1 and session["patient_id"] == patient["id"]
        with connect(live_url(server, sid, token_of(api)), open_timeout=30) as ws:  # generous: a loaded machine
            message = json.loads(ws.recv(timeout=120))
        applied = [t for t in message["threshold_tendons"] if t is not None]
        assert applied and all(t == pytest.approx(3.1) for t in applied), message["threshold_tendons"]
    finally:
        if sid is not None:
            api.post(f"/api/sessions/{sid}/stop")
            wait_status(api, sid, ENDED, timeout_s=180)
    assert page.external == [] and page.errors == []


def test_edit_and_delete_a_plan_which_asks_first(
    page: Page, server: ServerProcess, api: httpx.Client, treated: dict[str, Any]
) -> None:
    patient = treated
    open_dashboard(page, server, patient["id"])
    new_plan_in_the_form(page, "To be changed", "2.5")
    row = page.page.locator("#plans-table tbody tr:has-text('To be changed')")
    plan_id = int(row.get_attribute("data-plan") or 0)
    row.get_by_role("button", name="Edit").click()
    form = page.page.locator("#plan-form")
    form.get_by_label("Name").fill("Changed, by weeks")
    form.get_by_label("by weeks after surgery").check()
    page.page.get_by_role("button", name="Add a phase").click()
    phase = form.locator("fieldset.phase").first
    phase.get_by_label("From week").fill("0")
    phase.get_by_label("to week").fill("6")
    phase.get_by_label("Threshold, %").fill("1.8")
    for angle, text in (("AR", "-20, 20"), ("PE", "0, 90"), ("SE", "0, 60")):
        phase.get_by_label(f"{angle} range, °").fill(text)
    form.get_by_role("button", name="Save the changes").click()
    page.page.wait_for_selector("#plans-table tbody tr:has-text('Changed, by weeks')")
    stored = api.get(f"/api/plans/{plan_id}").json()
    assert stored["phases"][0]["threshold"]["overall_percent"] == 1.8 and stored["threshold"] is None
    assert stored["phases"][0]["range_of_motion"]["ar_deg"] == {"low": -20, "high": 20}
    assert "no surgery date" in page.page.locator("#plans-week-note").inner_text()

    row = page.page.locator(f"#plans-table tbody tr[data-plan='{plan_id}']")
    page.page.once("dialog", lambda d: d.dismiss())
    row.get_by_role("button", name="Delete").click()
    page.page.wait_for_timeout(500)
    assert api.get(f"/api/plans/{plan_id}").status_code == 200  # dismissed: kept
    page.page.once("dialog", lambda d: d.accept())
    row.get_by_role("button", name="Delete").click()
    page.page.wait_for_selector(f"#plans-table tbody tr[data-plan='{plan_id}']", state="detached", timeout=10000)
    assert api.get(f"/api/plans/{plan_id}").status_code == 404
    assert page.external == [] and page.errors == []


def test_a_plan_the_server_refuses_shows_why_in_the_form(
    page: Page, server: ServerProcess, treated: dict[str, Any]
) -> None:
    patient = treated
    open_dashboard(page, server, patient["id"])
    page.page.locator("#plan-editor summary").click()
    form = page.page.locator("#plan-form")
    form.get_by_label("Name").fill("Held AR out of range")
    form.get_by_label("Exercise mode").select_option("fixed_ar")
    form.get_by_label("Held AR, °").fill("-50")
    form.get_by_label("AR range, °").fill("-30, 30")
    form.get_by_label("PE range, °").fill("0, 120")
    form.get_by_label("SE range, °").fill("0, 90")
    form.get_by_role("button", name="Save the plan").click()
    error = form.locator(".error")
    page.page.wait_for_function("document.querySelector('#plan-form .error').textContent.length > 0")
    assert "held AR -50° is outside" in error.inner_text() and "-30..30" in error.inner_text()
    assert "_deg" not in error.inner_text(), error.inner_text()  # the field in words, not its API name
    page.errors.clear()  # the 422 in the console: expected


def test_the_plans_panel_is_accessible_and_readable(
    page: Page, server: ServerProcess, api: httpx.Client, treated: dict[str, Any]
) -> None:
    patient = treated
    phases = [
        {"label": "protection", "from_week": 0, "to_week": 5, "threshold": {"overall_percent": 1.5},
         "range_of_motion": {"ar_deg": {"low": -20, "high": 20}, "pe_deg": {"low": 0, "high": 90},
                             "se_deg": {"low": 0, "high": 60}}},
        {"label": "active", "from_week": 6, "to_week": 11, "threshold": {"overall_percent": 2.6},
         "range_of_motion": {"ar_deg": {"low": -45, "high": 45}, "pe_deg": {"low": 0, "high": 130},
                             "se_deg": {"low": 0, "high": 100}}},
    ]  # fmt: skip
    made = api.post("/api/plans", json={"name": "Rotator-cuff repair, weeks 0-11", "patient_id": patient["id"],
                                        "duration_s": 600.0, "phases": phases})  # fmt: skip
    assert made.status_code == 201, made.text
    open_dashboard(page, server, patient["id"])
    page.page.wait_for_selector("#plans-table tbody tr:has-text('Rotator-cuff repair')")
    page.page.locator("#plan-editor summary").click()
    page.page.get_by_label("by weeks after surgery").check()
    page.page.get_by_role("button", name="Add a phase").click()
    assert serious_violations(page.page) == []
    page.page.locator("#plan-week").fill("7")
    row = page.page.locator(f"#plans-table tr[data-plan='{made.json()['id']}']")
    assert "Week 7, weeks 6\u201311 (active): 2.6 %" in row.inner_text()  # the phase that applies, first
    SHOTS.mkdir(parents=True, exist_ok=True)  # with the other screenshots CI keeps (README, tests/test_web_screenshots)
    page.page.locator("#plans").screenshot(path=str(SHOTS / "plans.png"))
    assert page.external == [] and page.errors == []
