"""The browser side in a real headless Chromium against a real server: the OpenAPI docs with no internet,
the dashboard, and the patient view following a live session (map, zones, position, threshold change, end)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from api_server import ADMIN_PASSWORD, DEMO_MAPS, ENDED, ServerProcess, running_session, wait_status
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)

pytest_plugins = ("conftest_api",)


# The live sessions are api_server.BUSY: simulated as fast as it goes, long enough for the test, stopped at its end:
# the view works the same, and a shared machine's stalls (80 ms seen, the host's) cannot end it in the safe state
# for deadline misses.
@pytest.fixture
def live_session(api: httpx.Client) -> Iterator[int]:
    """A running session of the demo patient for one test, which may change it (its threshold) or stop it."""
    with running_session(api) as sid:
        yield sid


@pytest.fixture(scope="class")
def unchanged_live_session(api: httpx.Client) -> Iterator[int]:
    """One running session for the tests of a class that only read it (a session's start and stop take about
    20 s on a loaded machine); the class's tests run one after the other, so no other session wants the robot."""
    with running_session(api) as sid:
        yield sid


def view_state(page: Page) -> dict[str, Any]:
    return dict(page.page.evaluate("({...window.cuffguardView})"))


def wait_view(page: Page, condition: str, timeout_s: float = 20.0) -> dict[str, Any]:
    """The view's counters once `condition` (JavaScript) holds; on a timeout, an error that shows them."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        page.page.wait_for_function(f"window.cuffguardView && ({condition})", timeout=timeout_s * 1000)
    except PlaywrightTimeout:
        banner = page.page.locator("#banner").inner_text()
        raise AssertionError(f"not {condition!r} in {timeout_s} s: {view_state(page)}, banner {banner!r}") from None
    return view_state(page)


def test_api_docs_render_with_no_internet(page: Page, server: ServerProcess, api: httpx.Client) -> None:
    operations = sum(len(p) for p in api.get("/openapi.json").json()["paths"].values())
    page.page.goto(f"{server.url}/docs")
    page.login("clinician", ADMIN_PASSWORD)  # the schema is for logged-in users
    page.page.wait_for_selector(".opblock", timeout=20000)
    assert page.errors == ["console: Failed to load resource: the server responded with a status of 401 (Unauthorized)"]
    page.errors.clear()
    assert page.page.locator(".opblock").count() == operations
    assert page.external == [] and page.errors == []


def test_dashboard_login_patients_threshold_zone_preview(page: Page, server: ServerProcess, api: httpx.Client) -> None:
    page.page.goto(f"{server.url}/")
    page.login("nobody", "wrong-password")
    page.page.wait_for_selector("#login .error:not(:empty)")
    assert page.page.locator("#main").is_hidden()
    assert page.errors == ["console: Failed to load resource: the server responded with a status of 401 (Unauthorized)"]
    page.errors.clear()
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patients tbody tr")
    assert "Demo Patient" in page.page.locator("#patients").inner_text()

    # a new patient from the form; its strain maps uploaded (the API), then opened
    page.page.locator("#new-patient summary").click()
    form = page.page.locator("#patient-form")
    form.locator("[name=name]").fill("Browser Patient")
    form.locator("[name=p_base_shoulder_m]").fill("0, 0.9")  # two numbers: refused in the page, nothing sent
    form.locator("button[type=submit]").click()
    page.page.wait_for_selector("#patient-form .error:text('three numbers')")
    form.locator("[name=p_base_shoulder_m]").fill("0, 0.9, 0.8")
    form.locator("button[type=submit]").click()
    page.page.wait_for_selector("#patient-title:text('Browser Patient')")
    patient = next(p for p in api.get("/api/patients").json() if p["name"] == "Browser Patient")
    assert patient["p_base_shoulder_m"] == [0.0, 0.9, 0.8] and patient["threshold"]["overall_percent"] == 2.4
    page.page.wait_for_selector("#zones-form .error:not(:empty)")  # no maps yet: the preview says so
    page.errors.clear()  # (its 404s in the console: expected)

    # strain maps imported from a file through the form
    page.page.locator("#upload-form [name=file]").set_input_files(str(DEMO_MAPS))
    page.page.locator("#upload-form button[type=submit]").click()
    page.page.wait_for_selector("#maps tbody tr")
    assert len(api.get(f"/api/patients/{patient['id']}/maps").json()) == 1

    # the profile's range of motion edited: stored, and the zone preview then covers fewer maps
    page.page.locator("#edit-patient summary").click()
    page.page.locator("#edit-form [name=ar_deg]").fill("-60, 60")
    page.page.locator("#edit-form button[type=submit]").click()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        rom = api.get(f"/api/patients/{patient['id']}").json()["range_of_motion"]
        if rom["ar_deg"]["low"] != -90.0:
            break
        time.sleep(0.1)
    assert rom["ar_deg"] == {"low": -60.0, "high": 60.0} and rom["pe_deg"] == {"low": -20.0, "high": 160.0}

    page.page.goto(f"{server.url}/?patient={patient['id']}")
    page.page.wait_for_selector("#patient-title:text('Browser Patient')")
    # the zone preview: the map's PNG and the count of zones
    page.page.wait_for_function("document.getElementById('zones-image').naturalWidth > 100", timeout=20000)
    # the demo grid has AR -90, -86, ..., -2, 2, ..., 90: -58..58 (30 maps) and the neighbours -62 and 62
    assert "on the 32 maps" in page.page.locator("#zones-summary").inner_text()
    assert "zones on the" in page.page.locator("#zones-summary").inner_text()
    # a threshold with a per-tendon value and a reason: stored, in the history
    tf = page.page.locator("#threshold-form")
    tf.locator("[name=overall_percent]").fill("2.2")
    tf.locator("[name=infraspinatus]").fill("3")
    tf.locator("[name=reason]").fill("week 6: more range")
    tf.locator("button[type=submit]").click()
    page.page.wait_for_selector("#threshold-history li:text('week 6: more range')")
    now = api.get(f"/api/patients/{patient['id']}/threshold").json()
    assert now["overall_percent"] == 2.2 and now["per_tendon_percent"] == {"infraspinatus": 3.0}
    tf.locator("[name=overall_percent]").fill("0")  # out of range: the server's 422, shown in the form
    page.page.evaluate("document.querySelector('#threshold-form [name=overall_percent]').min = ''")
    tf.locator("button[type=submit]").click()
    page.page.wait_for_selector("#threshold-form .error:not(:empty)")
    assert api.get(f"/api/patients/{patient['id']}/threshold").json()["overall_percent"] == 2.2  # unchanged
    page.errors.clear()  # the refused request's 422 in the console: expected

    # maps generated with OpenSim from the built-in model, with a progress bar fed by the job's WebSocket
    gf = page.page.locator("#generate-form")
    gf.locator("[name=step]").select_option("6")
    gf.locator("button[type=submit]").click()
    page.page.wait_for_selector("#job:not([hidden])")
    page.page.wait_for_function("document.getElementById('job-progress').value > 0", timeout=120000)
    page.page.wait_for_selector("#maps tbody tr:nth-child(2)", timeout=180000)
    maps = api.get(f"/api/patients/{patient['id']}/maps").json()
    assert len(maps) == 2 and maps[-1]["grid"]["ar"]["step_deg"] == 6 and maps[-1]["levels"][0]["source"] == "opensim"
    assert "succeeded" in page.page.locator("#job-text").inner_text()
    options = page.page.locator("#session-form [name=map_id] option").all_inner_texts()
    assert len(options) == 2 and options[0].startswith(f"{maps[-1]['id']}:")  # the newest first
    assert page.external == [] and page.errors == []


def test_a_patient_account_gets_a_pointer_not_the_dashboard(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    made = api.post("/api/users", json={"username": "webpatient", "password": "long-enough-password", "role": "patient",
                                        "patient_id": 1})  # fmt: skip
    assert made.status_code in (201, 409), made.text
    page.page.goto(f"{server.url}/")
    page.login("webpatient", "long-enough-password")
    page.page.wait_for_selector("#patient-greeting:text('Hello, Demo Patient')")
    assert page.page.locator("#clinician").is_hidden() and page.page.locator("#patients").is_hidden()
    assert page.external == [] and page.errors == []  # no 403 from the clinicians' calls


def test_dashboard_runs_a_session_pause_resume_stop_summary(
    page: Page, server: ServerProcess, api: httpx.Client
) -> None:
    page.page.goto(f"{server.url}/?patient=1")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patient-title:text('Demo Patient')")
    sf = page.page.locator("#session-form")
    sf.locator("[name=mode]").select_option("fixed_ar")
    assert sf.locator("[name=mode_ar_deg]").is_visible() and not sf.locator("[name=mode_pe_deg]").is_visible()
    sf.locator("[name=mode_ar_deg]").fill("-30")
    sf.locator("[name=k_high_pos]").fill("700")
    sf.locator("[name=duration_s]").fill("3600")
    sf.locator("[name=realtime]").uncheck()  # simulated as fast as it goes: no deadlines on a shared machine
    sf.locator("button[type=submit]").click()
    page.page.wait_for_url("**/patient/*", timeout=20000)
    sid = int(page.page.url.rstrip("/").split("/")[-1])
    try:
        record = api.get(f"/api/sessions/{sid}").json()
        assert record["mode"] == "fixed_ar" and record["mode_ar_deg"] == -30 and record["realtime"] is False
        assert record["stiffness"]["k_high_pos"] == 700 and record["stiffness"]["k_low_pos"] is None
        wait_view(page, "window.cuffguardView.messages > 10")  # the token carried over: no second login
        page.page.click("#back")
        row = f"#sessions tr[data-session='{sid}']"  # its row in the dashboard's table
        page.page.wait_for_selector(f"{row} >> text=Pause")
        page.page.wait_for_function("document.getElementById('zones-image').naturalWidth > 100", timeout=20000)
        # each click once the table shows the state it leads to (the row is re-rendered when that changes)
        page.page.locator(row).get_by_role("button", name="Pause").click()
        wait_status(api, sid, ("paused",), timeout_s=10)
        page.page.wait_for_selector(f"{row} td:nth-child(2):text-is('paused')")
        page.page.locator(row).get_by_role("button", name="Resume").click()
        wait_status(api, sid, ("running",), timeout_s=10)
        page.page.wait_for_selector(f"{row} td:nth-child(2):text-is('running')")
        page.page.locator(row).get_by_role("button", name="Stop").click()
        done = wait_status(api, sid, ENDED)
        assert done["status"] == "finished" and done["reason"] == "operator stop", done
        page.page.wait_for_selector(f"{row} td:nth-child(2):text-is('finished: operator stop')")
        page.page.locator(row).get_by_role("button", name="Summary").click()
        page.page.wait_for_selector("#summary:has-text('stopped by: operator stop')")
    finally:
        api.post(f"/api/sessions/{sid}/stop")
        wait_status(api, sid, ENDED)
    assert page.external == [] and page.errors == []


def test_patient_view_follows_the_live_session(
    page: Page, server: ServerProcess, api: httpx.Client, live_session: int
) -> None:
    sid = live_session
    view = api.get(f"/api/sessions/{sid}/view").json()
    page.page.goto(f"{server.url}/patient/{sid}")
    page.login("clinician", ADMIN_PASSWORD)
    state = wait_view(page, "window.cuffguardView.messages > 20 && window.cuffguardView.alpha")
    # the map drawn is the telemetry's, with that map's zones; the readout shows the telemetry's angles
    assert state["mapIndex"] is not None and state["zonesDrawn"] == len(view["zones"][state["mapIndex"]])
    shown = page.page.evaluate(  # in one task: the readout and the state it was written from
        "({alpha: window.cuffguardView.alpha, map: window.cuffguardView.lastMap,"
        " text: document.querySelector('.readout').innerText})"
    )
    ar, pe, se = shown["alpha"]
    assert f"{ar:.0f}° (map {view['ar_deg'][shown['map']]:g}°)" in shown["text"]
    assert f"{pe:.0f}°" in shown["text"] and f"{se:.0f}°" in shown["text"]
    frames = state["frames"]
    time.sleep(1.0)
    later = view_state(page)
    assert later["frames"] > frames and later["messages"] > state["messages"]  # redrawn, still live
    # the canvas shows the map: many colours, not a blank frame
    colours = page.page.evaluate(
        """() => { const c = document.getElementById('map'); const d = c.getContext('2d')
                     .getImageData(0, 0, c.width, c.height).data; const s = new Set();
                   for (let i = 0; i < d.length; i += 4 * 97) s.add(d[i] << 16 | d[i + 1] << 8 | d[i + 2]);
                   return s.size; }"""
    )
    assert colours > 50

    # a threshold change while running: new zones in the control process (zones_version) and on the screen
    before = sum(len(z) for z in view["zones"])
    assert api.put(f"/api/sessions/{sid}/threshold", json={"overall_percent": 1.0}).status_code == 200
    changed = api.get(f"/api/sessions/{sid}/view").json()
    assert sum(len(z) for z in changed["zones"]) != before
    state = wait_view(page, "window.cuffguardView.messages > 0 && document.getElementById('threshold')"
                      ".textContent.startsWith('1 %')")  # fmt: skip
    state = wait_view(page, f"window.cuffguardView.zonesDrawn === {changed['zones']}[window.cuffguardView.mapIndex]"
                      ".length")  # fmt: skip

    # at 1 % much of the map is unsafe: the patient is guided, and the view says so
    wait_view(page, "document.getElementById('banner').textContent.includes('Guiding you back')")

    api.post(f"/api/sessions/{sid}/stop")
    ended = wait_status(api, sid, ENDED)
    wait_view(page, "window.cuffguardView.ended")
    # the view shows the end the API reports: "finished" by the stop, or, at 1 %, the safe state of the known limit
    # "a far safe pose" (docs/control.md: the closest safe pose can be ~100 deg away, the guidance saturates and a
    # joint exceeds twice its rated speed; the guard stops the session, as it must)
    banner = page.page.locator("#banner").inner_text()
    assert banner.startswith(f"Session ended: {ended['status']}"), banner
    assert ended["status"] == "finished" or "joint speeds" in ended["reason"], ended["reason"]
    assert page.external == [] and page.errors == []


class TestALiveSessionThatIsOnlyRead:
    """The view API and the 3D view of one running session, unchanged (one session for both)."""

    def test_view_api_matches_the_control_process_zones(self, api: httpx.Client, unchanged_live_session: int) -> None:
        from controller.maps import StrainMapSet
        from controller.zones import compute_zones

        view = api.get(f"/api/sessions/{unchanged_live_session}/view").json()
        maps = StrainMapSet.load(DEMO_MAPS)  # the demo patient's maps, imported on the server's first start
        assert view["ar_deg"] == maps.ar.tolist() and view["tendons"] == list(maps.tendons)
        expected = compute_zones(maps, 2.4, "mvee")
        assert [len(z) for z in view["zones"]] == [len(expected[i]) for i in range(len(maps.ar))]
        assert view["strain_max"][3][4][5] == pytest.approx(maps.combined()[3, 4, 5], abs=0.005)
        assert view["threshold"]["overall_percent"] == 2.4 and view["zone_method"] == "mvee"

    def test_the_3d_view_shows_the_live_session(
        self, page: Page, server: ServerProcess, api: httpx.Client, unchanged_live_session: int
    ) -> None:
        sid = unchanged_live_session
        status = api.get("/api/viewer").json()
        assert status["available"] and status["port"], status
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        wait_view(page, "window.cuffguardView.messages > 5")
        page.page.get_by_role("button", name="Show the 3D view").click()
        frame = page.page.frame_locator("#frame3d")
        frame.locator("canvas").first.wait_for(timeout=30000)  # viser's client, from the viser package
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            status = api.get("/api/viewer").json()
            if status["clients"] >= 1 and status["session_id"] == sid and status["updates"] > 10:
                break
            time.sleep(0.2)
        assert status["clients"] >= 1 and status["session_id"] == sid and status["error"] == "", status
        before = status["updates"]
        time.sleep(1.0)
        assert api.get("/api/viewer").json()["updates"] > before  # redrawn live (30 Hz at most)
        assert page.external == [], page.external  # nothing from the internet, viser's client included
