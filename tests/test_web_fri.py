"""The dashboard offers the robot over FRI where the server has one (CUFFGUARD_FRI_ROBOT), with the stand-in's own
fields (simulated patient, rate, real time) hidden for it, and only the stand-in where it has none; in a real
headless Chromium."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from api_server import ADMIN_PASSWORD, ServerProcess
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)

pytest_plugins = ("conftest_api",)


@pytest.fixture
def fri_server(tmp_path: Path) -> Iterator[ServerProcess]:
    env = {"CUFFGUARD_FRI_ROBOT": "127.0.0.1:30299", "CUFFGUARD_FRI_SEND_PERIOD_MS": "4"}
    server = ServerProcess(tmp_path / "data", env=env).start()
    try:
        yield server
    finally:
        server.stop()


def session_form(page: Page, server: ServerProcess) -> Any:
    page.page.goto(f"{server.url}/?patient=1")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patient-title:text('Demo Patient')")
    return page.page.locator("#session-form")


def test_the_dashboard_offers_the_fri_robot_where_configured(page: Page, fri_server: ServerProcess) -> None:
    sf = session_form(page, fri_server)
    texts = sf.locator("[name=backend] option").all_inner_texts()
    assert texts == ["MuJoCo stand-in (simulated patient)", "KUKA robot over FRI (127.0.0.1:30299)"]
    assert "127.0.0.1:30299 (250 Hz" in page.page.locator("#backend-note").inner_text()
    assert sf.locator("[name=scenario]").is_visible() and sf.locator("[name=rate_hz]").is_visible()
    sf.locator("[name=backend]").select_option("fri")
    assert not sf.locator("[name=scenario]").is_visible() and not sf.locator("[name=rate_hz]").is_visible()
    assert not sf.locator("[name=realtime]").is_visible() and sf.locator("[name=duration_s]").is_visible()
    sf.locator("[name=backend]").select_option("mujoco")
    assert sf.locator("[name=scenario]").is_visible()
    assert page.errors == [] and page.external == []


def test_without_a_fri_robot_only_the_stand_in_is_offered(page: Page, server: ServerProcess) -> None:
    sf = session_form(page, server)
    assert sf.locator("[name=backend] option").all_inner_texts() == ["MuJoCo stand-in (simulated patient)"]
    assert "no robot over FRI" in page.page.locator("#backend-note").inner_text()
