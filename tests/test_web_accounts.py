"""Accounts and the audit trail in the dashboard, in headless Chromium against a real server whose clinic is in
another time zone (Asia/Kolkata, UTC+05:30 all year): an admin deactivates a user (asked first; its token fails
at once), resets a password, the audit view shows the entries with the times in the clinic's zone and exports
them as CSV; the panels pass axe; screenshots of both in artifacts/screenshots/."""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import pytest
from accessibility import axe_source, inject, serious_violations  # noqa: F401  (a fixture)
from api_server import ADMIN_PASSWORD, ServerProcess, login
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)

ZONE, OFFSET = "Asia/Kolkata", timedelta(hours=5, minutes=30)
SHOTS = Path(__file__).resolve().parents[1] / "artifacts" / "screenshots"
PASSWORD = "a long enough pass phrase"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    proc = ServerProcess(tmp_path_factory.mktemp("accounts-data"), env={"CUFFGUARD_TIMEZONE": ZONE}).start()
    yield proc
    proc.stop()


@pytest.fixture(scope="module")
def api(server: ServerProcess) -> Iterator[httpx.Client]:
    with login(server.url) as client:
        yield client


@pytest.fixture
def page(chromium: Any, axe_source: str) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium, timeout_ms=60000) as p:  # a loaded machine: generous, never a fixed sleep
        inject(p.page, axe_source)
        yield p


def in_clinic_zone(iso: str, seconds: bool = True) -> str:
    return (datetime.fromisoformat(iso) + OFFSET).strftime("%Y-%m-%d %H:%M:%S" if seconds else "%Y-%m-%d %H:%M")


def test_a_bad_time_zone_keeps_the_server_from_starting(tmp_path: Path) -> None:
    proc = ServerProcess(tmp_path, env={"CUFFGUARD_TIMEZONE": "Mars/Olympus"})
    with pytest.raises(RuntimeError, match="Mars/Olympus"):
        proc.start(timeout_s=60)


def test_an_admin_deactivates_a_user_and_the_audit_view_shows_it(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    user = api.post("/api/users", json={"username": "web-clin", "password": PASSWORD, "role": "clinician"}).json()
    other = api.post("/api/users", json={"username": "web-svc", "password": PASSWORD, "role": "service"}).json()
    victim = login(server.url, "web-clin", PASSWORD)
    assert victim.get("/api/users/me").status_code == 200

    p = page.page
    p.goto(f"{server.url}/?patient=1")
    page.login("clinician", ADMIN_PASSWORD)
    row = p.locator("#accounts tbody tr", has_text="web-clin")
    row.wait_for()
    assert "active" in row.inner_text()
    # times in the clinic's zone: the demo maps' import time, as the strain-map table shows it
    maps = api.get("/api/patients/1/maps").json()
    p.wait_for_selector(f"#maps tbody td:text-is('{in_clinic_zone(maps[0]['created_at'], seconds=False)}')")
    assert ZONE in p.locator("#maps thead").inner_text()

    questions: list[str] = []
    p.once("dialog", lambda d: (questions.append(d.message), d.dismiss()))
    row.get_by_role("button", name="Deactivate web-clin").click()
    p.wait_for_timeout(300)
    assert questions and "Deactivate the account web-clin" in questions[0]
    assert victim.get("/api/users/me").status_code == 200  # dismissed: nothing changed
    p.once("dialog", lambda d: d.accept())
    row.get_by_role("button", name="Deactivate web-clin").click()
    p.wait_for_selector("#accounts tbody tr:has-text('web-clin'):has-text('deactivated')")
    assert victim.get("/api/users/me").status_code == 401  # at once
    assert row.get_by_role("button", name="Reactivate web-clin").is_visible()

    # a password reset: the account logs in with the temporary one and must choose its own
    p.locator("#accounts tbody tr", has_text="web-svc").get_by_role("button", name="Reset password of web-svc").click()
    p.fill("#reset-form [name=password]", "temporary pass phrase 9")
    p.click("#reset-form button[type=submit]")
    p.wait_for_selector("#accounts tbody tr:has-text('web-svc'):has-text('must choose a new password')")
    temporary = {"username": "web-svc", "password": "temporary pass phrase 9"}
    fresh = httpx.post(f"{server.url}/api/auth/token", data=temporary)
    assert fresh.status_code == 200 and fresh.json()["must_change_password"] is True

    # the audit view: the accounts' entries, newest first, in the clinic's zone
    form = p.locator("#audit-form")
    form.locator("[name=action]").select_option("user")
    form.get_by_role("button", name="Show").click()
    entry = p.locator("#audit tbody tr[data-action='user.deactivate']")
    entry.wait_for()
    audit = api.get("/api/audit", params={"action": "user.deactivate"}).json()[0]
    assert audit["target"]["id"] == user["id"]
    cells = entry.locator("td").all_inner_texts()
    assert cells[0] == in_clinic_zone(audit["when"]), (cells, audit["when"])
    assert cells[1] == "clinician" and cells[2] == "account deactivated" and cells[3] == "account web-clin"
    assert cells[4] == "active: true → false"
    assert p.locator("#audit tbody tr[data-action='user.password_reset']").count() == 1
    assert p.locator("#audit tbody tr[data-action='login']").count() == 0  # filtered: accounts only
    assert ZONE in p.locator("#audit-panel").inner_text()

    # the export: the same entries as a CSV file, with the times in UTC and in the clinic's zone
    with p.expect_download() as download:
        p.click("#audit-export")
    rows = list(csv.DictReader(io.StringIO(Path(download.value.path()).read_text(encoding="utf-8"))))
    exported = next(r for r in rows if r["action"] == "user.deactivate")
    assert datetime.fromisoformat(exported["when_clinic"]).utcoffset() == OFFSET
    assert datetime.fromisoformat(exported["when_utc"]) == datetime.fromisoformat(audit["when"])
    assert {r["action"] for r in rows} <= {"user.create", "user.deactivate", "user.password_reset", "user.update"}

    for details in p.locator("details").all():  # the folded forms too
        details.evaluate("d => (d.open = true)")
    assert serious_violations(p) == []
    SHOTS.mkdir(parents=True, exist_ok=True)
    p.wait_for_function("document.getElementById('zones-image').naturalWidth > 100")  # the layout settled
    p.locator("#accounts-panel").screenshot(path=str(SHOTS / "accounts.png"))
    p.locator("#audit-panel").screenshot(path=str(SHOTS / "audit.png"))
    victim.close()
    assert page.external == [] and page.errors == [], page.errors
    assert other["id"] > user["id"]


def test_a_clinician_without_the_admin_right_sees_no_accounts_or_audit(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    api.post("/api/users", json={"username": "plain-clin", "password": PASSWORD, "role": "clinician"})
    p = page.page
    p.goto(f"{server.url}/?patient=1")
    page.login("plain-clin", PASSWORD)
    p.wait_for_selector("#patient-title:text('Demo Patient')")
    assert p.locator("#accounts-panel").is_hidden() and p.locator("#audit-panel").is_hidden()
    assert p.locator("#my-account").is_visible()  # everyone changes their own password
    p.locator("#my-account summary").click()
    f = p.locator("#own-password-form")
    f.locator("[name=current_password]").fill(PASSWORD)
    f.locator("[name=new_password]").fill("my very own phrase 3")
    f.locator("[name=again]").fill("my very own phrase 3")
    f.get_by_role("button", name="Change my password").click()
    p.wait_for_selector("#own-password-form [role=status]:has-text('Your password is changed')")
    p.wait_for_selector("#login form", state="visible")  # then the login, with the new password
    page.errors.clear()  # the old token's 401s (the sessions' refresh) until then: expected, it stopped working
    page.login("plain-clin", "my very own phrase 3")
    p.wait_for_selector("#patient-title:text('Demo Patient')")
    assert page.external == [] and page.errors == [], page.errors


def test_reports_show_times_in_the_clinics_zone(api: httpx.Client) -> None:
    before = datetime.now(UTC) + OFFSET
    html = api.get("/api/patients/1/report").text
    signed = re.search(r"Signed by clinician \(clinician\) on (\d{4}-\d\d-\d\d \d\d:\d\d) (\S+)\.", html)
    assert signed is not None, html[-2000:]
    shown = datetime.strptime(signed.group(1), "%Y-%m-%d %H:%M").replace(tzinfo=UTC)
    assert signed.group(2) == "IST" and abs(shown - before.replace(second=0, microsecond=0)) <= timedelta(minutes=2)
