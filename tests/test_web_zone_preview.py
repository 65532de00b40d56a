"""The zone preview in the dashboard, in a real headless Chromium against a real server: at a threshold that
leaves most of the range of motion unsafe, a warning beside the preview (role=alert) that a physiotherapist cannot
miss; none at the thesis's threshold. Screenshot: artifacts/screenshots/zone-preview-warning.png."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
from api_server import ADMIN_PASSWORD, ServerProcess
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)

pytest_plugins = ("conftest_api",)

SHOTS = Path(__file__).resolve().parents[1] / "artifacts" / "screenshots"


def _preview_at(page: Page, threshold: str) -> None:
    form = page.page.locator("#zones-form")
    form.locator("[name=threshold]").fill(threshold)
    form.locator("button[type=submit]").click()
    page.page.wait_for_function(
        "t => document.getElementById('zones-summary').textContent.includes(`at ${t} %`)", arg=threshold, timeout=20000
    )


def test_the_preview_warns_when_most_of_the_range_of_motion_is_unsafe(
    page: Page, server: ServerProcess, api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    patient, _maps = patient_with_maps
    assert api.put(f"/api/patients/{patient['id']}/threshold", json={"overall_percent": 2.4}).status_code == 200
    page.page.goto(f"{server.url}/?patient={patient['id']}")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector(f"#patient-title:text('(patient {patient['id']})')")
    page.page.wait_for_function("document.getElementById('zones-image').naturalWidth > 100", timeout=20000)
    warning = page.page.locator("#zones-warning")
    assert warning.is_hidden()  # the thesis's 2.4 %: most of the range is safe
    assert "% of the range of motion is safe" in page.page.locator("#zones-summary").inner_text()

    _preview_at(page, "0.5")
    warning.wait_for(state="visible", timeout=10000)
    assert warning.get_attribute("role") == "alert"
    text = warning.inner_text()
    assert text.startswith("⚠ Only ") and "% of the range of motion is safe at this threshold" in text, text
    assert "check the threshold" in text, text
    assert "most of it is unsafe" in text and "guide the arm over long distances" in text, text
    box = warning.bounding_box()
    image = page.page.locator("#zones-image").bounding_box()
    assert box and image and box["height"] > 20 and box["y"] < image["y"]  # above the map, not below the fold
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.page.locator("#zone-preview-heading").locator("..").screenshot(path=str(SHOTS / "zone-preview-warning.png"))

    _preview_at(page, "3")  # most of the range safe again: the warning goes
    warning.wait_for(state="hidden", timeout=10000)
    assert page.external == [] and page.errors == []
