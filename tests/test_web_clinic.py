"""The dashboard's defects a clinic meets (issue 13, section 1), each in a real headless Chromium against a real
server: only the open patient's data on screen, trimmed names, a session refused at start can be started or
deleted, destructive actions ask first, a threshold with no safe pose asks, and messages in a clinician's words."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from api_server import (
    ADMIN_PASSWORD,
    BUSY,
    DEMO_MAPS,
    ENDED,
    ServerProcess,
    patient_body,
    running_session,
    stopped_after,
    wait_status,
)
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)

pytest_plugins = ("conftest_api",)


@pytest.fixture(scope="module")
def ended_session(api: httpx.Client) -> int:
    """A session of the demo patient that ran 2 s and ended, for the tests that only look at it (its summary, its
    report): one session for them all, a session's start and end take 10 to 20 s on a loaded machine."""
    with running_session(api, BUSY | {"duration_s": 2.0}) as sid:
        wait_status(api, sid, ENDED, timeout_s=90)
    return sid


def open_dashboard(page: Page, server: ServerProcess, patient_id: int) -> None:
    page.page.goto(f"{server.url}/?patient={patient_id}")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector(f"#patient-title:text('(patient {patient_id})')")


def open_patient(page: Page, patient_id: int) -> None:
    """Open another patient from the patient list, as a clinician does."""
    page.page.locator(f"#patients tbody tr:has(td:first-child:text-is('{patient_id}'))").get_by_role("button").click()
    page.page.wait_for_selector(f"#patient-title:text('(patient {patient_id})')")


def test_only_the_open_patients_data_is_on_screen(
    page: Page, server: ServerProcess, api: httpx.Client, ended_session: int
) -> None:
    sid = ended_session  # a finished session of the demo patient, whose summary the clinician looks at
    fresh = api.post("/api/patients", json=patient_body(name="No Maps Yet", threshold={"overall_percent": 2.4})).json()
    not_found: list[str] = []  # the preview's 404s for the patient without maps; their console lines come late
    page.page.on("response", lambda r: r.status == 404 and not_found.append(r.url))

    open_dashboard(page, server, 1)
    page.page.wait_for_function("document.getElementById('zones-image').naturalWidth > 100", timeout=20000)
    assert "zones on the" in page.page.locator("#zones-summary").inner_text()
    row = f"#sessions tr[data-session='{sid}']"
    page.page.locator(row).get_by_role("button", name="Summary").click()
    page.page.wait_for_selector(f"#summary:has-text('Session {sid}')")

    open_patient(page, fresh["id"])  # no maps: nothing of the demo patient may stay
    page.page.wait_for_selector("#zones-form .error:has-text('no strain maps yet')")
    assert "zones on the" not in page.page.locator("#zones-summary").inner_text()
    assert page.page.locator("#zones-image").is_hidden()
    assert page.page.locator("#summary").is_hidden() and page.page.locator("#summary").inner_text() == ""
    assert "POST" not in page.page.locator("#zones-form .error").inner_text()  # the clinician's words
    page.errors.clear()  # the 404s of the preview in the console: expected

    # maps imported through the form: the preview appears without reopening the patient
    page.page.locator("#upload-form [name=file]").set_input_files(str(DEMO_MAPS))
    page.page.locator("#upload-form button[type=submit]").click()
    page.page.wait_for_function("document.getElementById('zones-image').naturalWidth > 100", timeout=30000)
    assert "zones on the" in page.page.locator("#zones-summary").inner_text()
    assert page.page.locator("#zones-form .error").inner_text() == ""
    assert not_found and all(f"/api/patients/{fresh['id']}/zones" in url for url in not_found), not_found
    errors = [e for e in page.errors if "status of 404 (Not Found)" not in e]  # those 404s, logged after the clear
    assert page.external == [] and errors == []


@pytest.mark.parametrize("name", ["   ", "\t", "a\x00b", "line\nbreak"])
def test_a_blank_name_or_one_with_control_characters_is_refused(api: httpx.Client, name: str) -> None:
    response = api.post("/api/patients", json=patient_body(name=name))
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"][-1] == "name"
    one = api.post("/api/patients", json=patient_body()).json()
    assert api.patch(f"/api/patients/{one['id']}", json={"name": name}).status_code == 422
    assert api.get(f"/api/patients/{one['id']}").json()["name"] == one["name"]  # unchanged


def test_a_name_is_stored_trimmed(api: httpx.Client) -> None:
    made = api.post("/api/patients", json=patient_body(name="  Ann Example  ")).json()
    assert made["name"] == "Ann Example"


@pytest.fixture(scope="class")
def busy_robot(api: httpx.Client) -> Iterator[int]:
    """A running session of the demo patient (BUSY) for the tests of a class that only read it: one session for
    them all; the class's tests run one after the other, so no other session wants the robot meanwhile."""
    with running_session(api) as sid:
        yield sid


class TestWhileASessionRuns:
    """What the dashboard and the session screen show while the demo patient's session runs."""

    def test_a_session_refused_at_start_can_be_started_later_or_deleted(
        self, page: Page, server: ServerProcess, api: httpx.Client, busy_robot: int
    ) -> None:
        busy = busy_robot
        open_dashboard(page, server, 1)
        sf = page.page.locator("#session-form")
        sf.locator("[name=realtime]").uncheck()
        sf.locator("button[type=submit]").click()
        page.page.wait_for_selector("#session-form .error:has-text('created but not started')")
        assert f"runs session {busy}" in page.page.locator("#session-form .error").inner_text()
        refused = max(s["id"] for s in api.get("/api/sessions?patient_id=1").json())
        assert api.get(f"/api/sessions/{refused}").json()["status"] == "created"
        row = f"#sessions tr[data-session='{refused}']"
        page.page.wait_for_selector(f"{row} >> text=Start")
        page.errors.clear()  # the 409 in the console: expected
        # a session that ran cannot be deleted; the refused one can, after a confirmation
        assert api.delete(f"/api/sessions/{busy}").status_code == 409
        page.page.once("dialog", lambda d: d.dismiss())
        page.page.locator(row).get_by_role("button", name="Delete").click()
        page.page.wait_for_timeout(500)
        assert api.get(f"/api/sessions/{refused}").status_code == 200  # dismissed: kept
        page.page.once("dialog", lambda d: d.accept())
        page.page.locator(row).get_by_role("button", name="Delete").click()
        page.page.wait_for_selector(row, state="detached", timeout=10000)
        assert api.get(f"/api/sessions/{refused}").status_code == 404
        assert page.external == [] and page.errors == []

    def test_a_patient_sees_no_session_controls(
        self, page: Page, server: ServerProcess, api: httpx.Client, busy_robot: int
    ) -> None:
        made = api.post("/api/users", json={"username": "controls-patient", "password": "a-long-patient-pw",
                                            "role": "patient", "patient_id": 1})  # fmt: skip
        assert made.status_code in (201, 409), made.text
        sid = busy_robot
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("controls-patient", "a-long-patient-pw")
        page.page.wait_for_function("window.cuffguardView && window.cuffguardView.messages > 5", timeout=20000)
        page.page.wait_for_timeout(500)
        assert page.page.locator("#controls").is_hidden()
        assert page.external == [] and page.errors == []


def test_deleting_maps_asks_first(
    page: Page, server: ServerProcess, patient_with_maps: tuple[dict[str, Any], dict[str, Any]], api: httpx.Client
) -> None:
    patient, maps = patient_with_maps
    open_dashboard(page, server, int(patient["id"]))
    row = f"#maps tbody tr:has(td:text-is('{maps['id']}'))"
    questions: list[str] = []
    page.page.once("dialog", lambda d: (questions.append(d.message), d.dismiss()))
    page.page.locator(row).get_by_role("button", name="Delete").click()
    page.page.wait_for_timeout(500)
    assert questions and "Delete strain maps" in questions[0]
    assert len(api.get(f"/api/patients/{patient['id']}/maps").json()) == 1  # dismissed: kept
    page.page.once("dialog", lambda d: d.accept())
    page.page.locator(row).get_by_role("button", name="Delete").click()
    page.page.wait_for_selector(row, state="detached", timeout=10000)
    assert api.get(f"/api/patients/{patient['id']}/maps").json() == []
    page.page.wait_for_selector("#zones-form .error:has-text('no strain maps yet')")  # the preview follows
    page.errors.clear()  # the preview's 404s: expected
    assert page.external == [] and page.errors == []


def test_a_threshold_that_leaves_no_safe_pose_asks_first(
    page: Page, server: ServerProcess, patient_with_maps: tuple[dict[str, Any], dict[str, Any]], api: httpx.Client
) -> None:
    patient, _maps = patient_with_maps
    assert api.put(f"/api/patients/{patient['id']}/threshold", json={"overall_percent": 2.4}).status_code == 200
    before = 2.4
    # a range of motion of high strain (AR 60..90, PE 100..160, SE 0..30): at 1 % no safe pose is left in it
    rom = {"ar_deg": {"low": 60, "high": 90}, "pe_deg": {"low": 100, "high": 160}, "se_deg": {"low": 0, "high": 30}}
    assert api.patch(f"/api/patients/{patient['id']}", json={"range_of_motion": rom}).status_code == 200
    warning = api.get(f"/api/patients/{patient['id']}/zones", params={"threshold": 1.0}).json()["warning"]
    assert warning, "1 % should leave no safe pose in that range on the demo maps"
    open_dashboard(page, server, int(patient["id"]))
    tf = page.page.locator("#threshold-form")
    tf.locator("[name=overall_percent]").fill("1")
    questions: list[str] = []
    page.page.once("dialog", lambda d: (questions.append(d.message), d.dismiss()))
    tf.locator("button[type=submit]").click()
    page.page.wait_for_timeout(1500)
    assert questions and "anyway" in questions[0]
    assert api.get(f"/api/patients/{patient['id']}/threshold").json()["overall_percent"] == before  # not saved
    # a threshold that leaves safe poses is saved with no question
    tf.locator("[name=overall_percent]").fill("3")
    tf.locator("[name=reason]").fill("week 8")
    tf.locator("button[type=submit]").click()
    page.page.wait_for_selector("#threshold-history li:text('week 8')")
    assert api.get(f"/api/patients/{patient['id']}/threshold").json()["overall_percent"] == 3.0
    assert page.external == [] and page.errors == []


def test_messages_name_the_field_in_a_clinicians_words(
    page: Page, server: ServerProcess, patient: dict[str, Any], api: httpx.Client
) -> None:
    body = {"range_of_motion": {"pe_deg": {"low": -30, "high": 160}}}
    detail = api.patch(f"/api/patients/{patient['id']}", json=body).json()["detail"]
    assert "Value error" not in detail[0]["msg"] and detail[0]["msg"].startswith("the PE range must lie within")
    open_dashboard(page, server, int(patient["id"]))
    page.page.locator("#edit-patient summary").click()
    page.page.locator("#edit-form [name=pe_deg]").fill("-30, 160")
    page.page.locator("#edit-form button[type=submit]").click()
    page.page.wait_for_selector("#edit-form .error:not(:empty)")
    text = page.page.locator("#edit-form .error").inner_text()
    assert text.startswith("range of motion: the PE range must lie within -20..160°"), text
    assert "Value error" not in text and "{" not in text
    page.errors.clear()  # the 422 in the console: expected


def test_the_session_screen_has_stop_pause_resume_and_the_threshold(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    with running_session(api) as sid:
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        stop = page.page.locator("#controls #stop")
        stop.wait_for(state="visible", timeout=20000)
        box = stop.bounding_box()
        assert box is not None and box["height"] >= 44 and box["width"] >= 120  # large: a target hit in a hurry
        page.page.mouse.wheel(0, 2000)  # scrolled down: still in view (sticky)
        page.page.wait_for_timeout(300)
        assert stop.is_visible() and (stop.bounding_box() or {"y": -1})["y"] >= 0
        page.page.locator("#controls #pause").click()
        wait_status(api, sid, ("paused",), timeout_s=10)
        page.page.locator("#controls #resume").wait_for(state="visible", timeout=10000)
        page.page.locator("#controls #resume").click()
        wait_status(api, sid, ("running",), timeout_s=10)
        page.page.locator("#session-threshold").fill("3")
        page.page.locator("#session-threshold-form button[type=submit]").click()
        deadline = time.monotonic() + 10
        while api.get(f"/api/sessions/{sid}").json()["threshold"]["overall_percent"] != 3.0:
            assert time.monotonic() < deadline, api.get(f"/api/sessions/{sid}").json()["threshold"]
            time.sleep(0.2)
        stop.click()
        done = wait_status(api, sid, ENDED, timeout_s=30)
        assert done["reason"] == "operator stop", done
        page.page.locator("#controls").wait_for(state="hidden", timeout=10000)
        page.page.wait_for_selector("#banner:has-text('Session ended')")
    assert page.external == [] and page.errors == []


def test_the_patient_view_says_why_the_arm_is_guided_in_words_and_shape(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    # exp3 on the demo maps meets a zone near 1.8 s of session time and is guided out (docs/control.md)
    sid = api.post("/api/sessions", json=BUSY | {"duration_s": 12.0}).json()["id"]
    page.page.goto(f"{server.url}/patient/{sid}")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#banner")
    with stopped_after(api, sid):
        assert api.post(f"/api/sessions/{sid}/start").status_code == 200
        page.page.wait_for_selector("#banner.unsafe:has-text('strain zone:')", timeout=30000)
        text = page.page.locator("#banner").inner_text()
        assert text.startswith("⚠ Guiding you back to a safe pose (strain zone: "), text
        guiding_colour = page.page.eval_on_selector("#banner", "b => getComputedStyle(b).backgroundColor")
        page.page.wait_for_selector("#banner.safe:has-text('✓ Safe')", timeout=30000)  # guided out (8.4 s)
        safe_colour = page.page.eval_on_selector("#banner", "b => getComputedStyle(b).backgroundColor")
        assert contrast(safe_colour, guiding_colour) >= 3.0, (safe_colour, guiding_colour)
    assert page.external == [] and page.errors == []


def contrast(a: str, b: str) -> float:
    """WCAG 2 contrast ratio of two CSS rgb() colours."""

    def luminance(css: str) -> float:
        channels = [int(x) / 255 for x in css[css.index("(") + 1 : css.index(")")].split(",")[:3]]
        lin = [c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4 for c in channels]
        return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]

    hi, lo = sorted((luminance(a), luminance(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


def test_the_patients_page_shows_progress_and_exports_csv(
    page: Page, server: ServerProcess, patient_with_maps: tuple[dict[str, Any], dict[str, Any]], api: httpx.Client
) -> None:
    patient, _maps = patient_with_maps
    pid = int(patient["id"])
    assert api.put(f"/api/patients/{pid}/threshold", json={"overall_percent": 2.4}).status_code == 200
    open_dashboard(page, server, pid)
    page.page.wait_for_selector("#progress-text:has-text('No ended session yet')")
    assert page.page.locator("#progress-image").is_hidden() and page.page.locator("#progress-csv").is_hidden()
    with running_session(api, BUSY | {"patient_id": pid, "duration_s": 2.0}) as sid:
        wait_status(api, sid, ENDED, timeout_s=90)
    page.page.reload()
    page.page.wait_for_selector(f"#patient-title:text('(patient {pid})')")
    page.page.wait_for_function("document.getElementById('progress-image').naturalWidth > 100", timeout=30000)
    assert f"session {sid}" in (page.page.locator("#progress-image").get_attribute("alt") or "")
    with page.page.expect_download() as download:
        page.page.locator("#progress-csv").click()
    text = open(download.value.path(), encoding="utf-8").read()
    assert text.startswith("session_id,date,status") and f"\n{sid}," in text
    assert page.external == [] and page.errors == []


def test_reports_open_from_the_dashboard(
    page: Page, server: ServerProcess, api: httpx.Client, ended_session: int
) -> None:
    sid = ended_session
    open_dashboard(page, server, 1)
    row = f"#sessions tr[data-session='{sid}']"
    page.page.wait_for_selector(f"{row} >> text=Report")
    with page.context.expect_page() as tab:
        page.page.locator(row).get_by_role("button", name="Report").click()
    report = tab.value
    report.wait_for_selector("h1:has-text('session report')", timeout=30000)
    assert "Signed by clinician" in report.inner_text("footer")
    assert report.eval_on_selector("h2", "h => getComputedStyle(h).borderBottomStyle") == "solid"  # styled
    with page.page.expect_download() as download:
        page.page.locator(row).get_by_role("button", name="PDF").click()
    assert open(download.value.path(), "rb").read(5) == b"%PDF-"
    assert page.external == [] and page.errors == []
