"""The dashboard at a fresh server's first login (issue 12): the one-time password from DATA/initial-admin-password
logs in to a change-password form, not the dashboard; a weak or mistyped new one is refused there with the
reason; a good one opens the dashboard, and from then on only the new password logs in."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from api_server import ServerProcess
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)

NEW_PASSWORD = "seven green herons at dawn"


@pytest.fixture
def fresh_server(tmp_path: Path) -> Iterator[ServerProcess]:
    server = ServerProcess(tmp_path, env={"CUFFGUARD_ADMIN_PASSWORD": ""}).start()
    yield server
    server.stop()


def test_the_first_login_asks_for_a_password_of_ones_own(page: Page, fresh_server: ServerProcess) -> None:
    one_time = (fresh_server.data_dir / "initial-admin-password").read_text().strip()
    page.page.goto(f"{fresh_server.url}/")
    page.login("clinician", one_time)
    page.page.wait_for_selector("text=Choose your own password")
    assert page.page.locator("#main").is_hidden()
    for new, again, message in (
        ("aaaaaaaaaaaaaaaa", "aaaaaaaaaaaaaaaa", "too easy to guess"),
        (NEW_PASSWORD, NEW_PASSWORD + "!", "the two new passwords differ"),
    ):
        page.page.fill("#new-password", new)
        page.page.fill("#new-password-again", again)
        page.page.click("button[type=submit]")
        page.page.wait_for_selector(f"#login .error:has-text('{message}')")
    page.errors.clear()  # the refused change's 422 in the console: expected
    page.page.fill("#new-password", NEW_PASSWORD)
    page.page.fill("#new-password-again", NEW_PASSWORD)
    page.page.click("button[type=submit]")
    page.page.wait_for_selector("#patients tbody tr")  # the dashboard, logged in with the new password
    assert "Demo Patient" in page.page.locator("#patients").inner_text()
    # every threshold input takes the clinical range from GET /api/options, per tendon too
    bounds = page.page.evaluate(
        "[...document.querySelectorAll('#threshold-form input[type=number], #patient-form [name=overall_percent],"
        " #zones-form [name=threshold]')].map((i) => [i.name, i.min, i.max])"
    )
    assert len(bounds) == 7 and all(b[1:] == ["0.5", "10"] for b in bounds), bounds
    assert page.external == [] and page.errors == []
    assert not (fresh_server.data_dir / "initial-admin-password").exists()
    for password, status in ((one_time, 401), (NEW_PASSWORD, 200)):
        r = httpx.post(f"{fresh_server.url}/api/auth/token", data={"username": "clinician", "password": password})
        assert r.status_code == status
