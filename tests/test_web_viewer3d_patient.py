"""The 3D view (viser, through the API's proxy) as the patient sees it, in a real headless Chromium: viser's
control panel (its developer tools) is minimized to a rail, so the scene fills the frame (issue 13, section 3:
"no developer panel for the patient")."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from api_server import ServerProcess, running_session
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)

pytest_plugins = ("conftest_api",)
PATIENT = ("viewer-patient", "a-long-patient-pw")


@pytest.fixture
def page(chromium: Any) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium, timeout_ms=120000) as p:  # a loaded machine: generous, never a fixed sleep
        yield p


def test_the_patients_3d_view_opens_with_viser_s_panel_minimized(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    made = api.post("/api/users", json={"username": PATIENT[0], "password": PATIENT[1], "role": "patient",
                                        "patient_id": 1})  # fmt: skip
    assert made.status_code in (201, 409), made.text
    with running_session(api) as sid:
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login(*PATIENT)
        page.page.get_by_role("button", name="Show the 3D view").click()
        frame = page.page.frame_locator("#frame3d")
        canvas = frame.locator("canvas").first
        canvas.wait_for()
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            status = api.get("/api/viewer").json()
            if status["clients"] >= 1 and status["session_id"] == sid and status["updates"] > 10:
                break
            time.sleep(0.2)
        # viser lays out its panel once the theme and placement messages arrive: wait for the layout to settle
        box = page.page.locator("#frame3d").bounding_box()
        assert box is not None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            width = (canvas.bounding_box() or {"width": 0})["width"]
            if width >= 0.9 * box["width"]:
                break
            time.sleep(0.2)
        expanded = frame.locator("[aria-expanded=true]").count()
        assert width >= 0.9 * box["width"], (width, box["width"])  # the panel a rail at most, the scene full width
        assert expanded == 0  # no panel of viser's open (an expanded one says aria-expanded=true)
    assert page.external == [], page.external
