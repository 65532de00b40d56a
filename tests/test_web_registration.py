"""The dashboard's shoulder registration in a real headless Chromium against a real server: run a registration
from the patient page (the stand-in sweeps the arm), read its fit, accept it into the profile."""

from __future__ import annotations

import os

import httpx
import numpy as np
from api_server import ADMIN_PASSWORD, DEMO_MAPS, ServerProcess, patient_body
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)
from test_api_sessions import wait_status

pytest_plugins = ("conftest_api",)


def test_dashboard_runs_a_registration_and_accepts_it(page: Page, server: ServerProcess, api: httpx.Client) -> None:
    made = api.post("/api/patients", json=patient_body(name="Registration Patient",
                                                       threshold={"overall_percent": 2.4}))  # fmt: skip
    assert made.status_code == 201, made.text
    pid = made.json()["id"]
    with open(DEMO_MAPS, "rb") as f:
        assert api.post(f"/api/patients/{pid}/maps", files={"file": ("demo.npz", f)}).status_code == 201
    page.page.goto(f"{server.url}/?patient={pid}")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patient-title:text('Registration Patient')")
    page.page.locator("#session-form [name=realtime]").uncheck()  # as fast as it goes: no deadlines here
    panel = page.page.locator("#registration")
    panel.locator("#registration-form button[type=submit]").click()
    page.page.wait_for_selector("#registration-result:has-text('GOOD')", timeout=120000)
    text = panel.locator("#registration-result").inner_text()
    assert "shoulder centre" in text and "residual RMS" in text
    sid = max(s["id"] for s in api.get(f"/api/sessions?patient_id={pid}").json() if s["mode"] == "transparent")
    fit = api.get(f"/api/sessions/{sid}/summary").json()["registration"]["fit"]
    accept = panel.locator("#registration-accept")
    assert accept.is_visible()
    accept.locator("[name=reason]").fill("set up at the robot")
    if os.environ.get("CUFFGUARD_SCREENSHOTS"):
        page.page.locator("#registration").screenshot(path=os.environ["CUFFGUARD_SCREENSHOTS"] + "/registration.png")
    accept.locator("button[type=submit]").click()
    page.page.wait_for_selector("#registration-status:has-text('Accepted')")
    record = api.get(f"/api/patients/{pid}").json()
    assert record["p_base_shoulder_m"] == [round(v, 5) for v in fit["centre_m"]]
    assert np.linalg.norm(np.array(record["p_base_shoulder_m"]) - [0.0, 0.9, 0.8]) <= 0.01  # the simulated one
    page.page.wait_for_selector(f"#patient-details:has-text('{record['p_base_shoulder_m'][1]}')")  # shown anew
    assert accept.is_hidden()
    # the session's summary in the table says it guided nothing, and shows the fit
    page.page.locator(f"#sessions tr[data-session='{sid}']").get_by_role("button", name="Summary").click()
    page.page.wait_for_selector("#summary:has-text('no guidance (a shoulder registration)')")
    assert "shoulder centre" in page.page.locator("#summary").inner_text()
    if os.environ.get("CUFFGUARD_SCREENSHOTS"):
        page.page.locator("#registration").screenshot(path=os.environ["CUFFGUARD_SCREENSHOTS"] + "/accepted.png")
    assert page.external == [] and page.errors == []


def test_the_patient_view_of_a_registration_never_says_guiding(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    """The robot does not guide in a registration: the patient's screen must not say it does, in a zone or not."""
    body = {"patient_id": 1, "mode": "transparent", "scenario": "registration", "realtime": False,
            "duration_s": 3600.0, "rate_hz": 200.0}  # fmt: skip
    sid = api.post("/api/sessions", json=body).json()["id"]
    assert api.post(f"/api/sessions/{sid}/start").status_code == 200
    try:
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        page.page.wait_for_selector("#banner:has-text('registration')", timeout=30000)
        seen = set()
        for _ in range(300):  # up to 30 s of the sweep, until it is in a zone (about 30 % of its time)
            seen.add(page.page.locator("#banner").inner_text())
            if any("not guided" in text for text in seen):
                break
            page.page.wait_for_timeout(100)
        assert any("In an unsafe zone, not guided" in text for text in seen), seen
        assert not any("Guiding" in text for text in seen), seen
        assert all("registration" in text for text in seen if "Session ended" not in text), seen
    finally:
        api.post(f"/api/sessions/{sid}/stop")
        wait_status(api, sid, ("finished", "failed", "safe_state"))
    assert page.external == [] and page.errors == []
