"""The clinician's session screen (the patient view, web/session_panels.js) in a real headless Chromium under the
server's Content-Security-Policy: the plan a session runs (its name, the plan's phases with the session's own
marked; a plan changed or deleted since), and, on a server with --foxglove-live, the WebSocket address to type
into Foxglove (the one the relay serves, without the token; no link to app.foxglove.dev), shown while the session
runs only, and which of Foxglove's apps can open it (its web app: a page of its origin does, in Chromium). A
patient sees neither. Both screens pass the accessibility check; screenshots in artifacts/."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from accessibility import axe_source, inject, serious_violations  # noqa: F401  (a fixture)
from api_server import ADMIN_PASSWORD, BUSY, ENDED, ServerProcess, login, running_session, wait_status
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)
from test_api_sessions import token_of
from test_log_live import FoxgloveClient, connect_when_up
from test_web_csp import RECORD, violations, wait_until
from test_web_traces import uplot  # noqa: F401  (a fixture)

from app.core.origins import FOXGLOVE_WEB_APP
from app.core.paths import REPO_ROOT

pytest_plugins = ("conftest_api",)
SHOTS = REPO_ROOT / "artifacts" / "screenshots"
PATIENT = ("panels-patient", "a-long-patient-pw")
ROM = {"ar_deg": {"low": -60, "high": 60}, "pe_deg": {"low": -20, "high": 140}, "se_deg": {"low": 0, "high": 120}}
PHASES: list[dict[str, Any]] = [
    {"label": "protection", "from_week": 0, "to_week": 5, "threshold": {"overall_percent": 2.0},
     "range_of_motion": ROM},
    {"label": "early active", "from_week": 6, "to_week": 11, "threshold": {"overall_percent": 2.4},
     "range_of_motion": ROM},
    {"label": "strengthening", "from_week": 12, "to_week": 26, "threshold": {"overall_percent": 3.0},
     "range_of_motion": ROM},
]  # fmt: skip
WEB_APP = FOXGLOVE_WEB_APP  # the Origin of Foxglove's web app's pages, allowed by default
WEB_APP_PAGE = "<!doctype html><title>a page of app.foxglove.dev's origin</title>"  # served by the test's route
HTTPS_OR_LOOPBACK = ("From Foxglove's web app (app.foxglove.dev; if the browser asks whether it may connect to devices"
                     " on your local network, allow it), its desktop app or a script.")  # fmt: skip
PLAIN_HTTP = ("From Foxglove's desktop app or a script, not from its web app (app.foxglove.dev): this server is not"
              " served over HTTPS, and browsers block a page on https from opening a ws:// address (ask for HTTPS,"
              " wss://).")  # fmt: skip
APPS_TEXT = """async () => {
  const { appsText } = await import("/web/session_panels.js");
  return [appsText("https:", "clinic.example"), appsText("http:", "127.0.0.1"), appsText("http:", "clinic.example")];
}"""
# Foxglove's side of the connection, in the page: the subprotocol, then the server's info and its channels
OPEN_AS_FOXGLOVE = """(url) => new Promise((resolve) => {
  const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
  ws.binaryType = "arraybuffer";
  ws.onmessage = (event) => {
    if (typeof event.data !== "string") return;
    const message = JSON.parse(event.data);
    if (message.op !== "advertise") return;
    resolve({ protocol: ws.protocol, topics: message.channels.map((c) => c.topic) });
    ws.close();
  };
  ws.onclose = (event) => resolve({ closed: event.code, reason: event.reason });
  setTimeout(() => resolve({ timeout: true }), 30000);
})"""
OPEN_PLAIN_WS = """() => {
  try { new WebSocket("ws://192.0.2.10:8000/api/sessions/1/foxglove"); return "constructed"; }
  catch (e) { return e.name; }
}"""
SHOWN = "!document.getElementById('{}').hidden"


@pytest.fixture
def page(chromium: Any, axe_source: str, uplot: None) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium, enforce_csp=True, init_scripts=(RECORD,), timeout_ms=120000) as p:
        inject(p.page, axe_source)
        yield p


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    proc = ServerProcess(tmp_path_factory.mktemp("live-panel-data"), env={"CUFFGUARD_FOXGLOVE_LIVE": "1"}).start()
    yield proc
    proc.stop()


def shot(page: Page, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)  # with the other screenshots CI keeps (tests/test_web_screenshots.py)
    page.page.screenshot(path=str(SHOTS / f"{name}.png"), full_page=True)


def clean(page: Page) -> None:
    assert serious_violations(page.page) == []
    found = violations(page)
    assert found == [] and page.external == [] and page.errors == [], (found, page.external, page.errors)


def test_a_live_session_shows_the_address_for_foxglove_and_it_is_the_one_served(
    page: Page, live_server: ServerProcess
) -> None:
    with login(live_server.url) as api, running_session(api) as sid:
        page.page.goto(f"{live_server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        wait_until(page, SHOWN.format("foxglove-panel"), 60)
        wait_until(page, "(window.cuffguardView.traces || {}).points > 12", 120)  # the screen as it is in use
        address = page.page.locator("#foxglove-address").inner_text()
        assert address == live_server.url.replace("http://", "ws://") + f"/api/sessions/{sid}/foxglove"
        token = token_of(api)
        page_token = page.page.evaluate("sessionStorage.getItem('cuffguard.token')")
        text = page.page.locator("#foxglove-panel").inner_text()
        assert page_token not in page.page.content() and "?token=" in text and "never into a link" in text
        assert page.page.locator("a[href*='foxglove.dev']").count() == 0  # typed into the dialog, never a ds.url link
        assert page.page.locator("#plan-panel").is_hidden()  # not made from a plan
        with connect_when_up(f"{address}?token={token}") as ws:  # as Foxglove's dialog opens it
            client = FoxgloveClient(ws)
            assert "/joint_state" in {c["topic"] for c in client.channels.values()}
        # what the panel says of Foxglove's web app (docs/logs.md), and that it holds in Chromium: a page of its
        # origin opens this address (ws:// to loopback: no mixed content) once the user lets that public site reach
        # the local network (Chromium's local network access prompt; refused without), and gets the channels
        assert page.page.locator("#foxglove-apps").inner_text() == HTTPS_OR_LOOPBACK
        assert page.page.evaluate(APPS_TEXT) == [HTTPS_OR_LOOPBACK, HTTPS_OR_LOOPBACK, PLAIN_HTTP]
        for allowed in (False, True):
            with open_page(page.context.browser) as web_app:
                if allowed:
                    web_app.context.grant_permissions(["local-network-access"], origin=WEB_APP)
                web_app.page.route(f"{WEB_APP}/**", lambda r: r.fulfill(body=WEB_APP_PAGE, content_type="text/html"))
                web_app.page.goto(f"{WEB_APP}/")
                got = web_app.page.evaluate(OPEN_AS_FOXGLOVE, f"{address}?token={token}")
                if allowed:
                    assert got.get("protocol") == "foxglove.sdk.v1" and "/joint_state" in got["topics"], got
                else:  # refused by the browser (its console says why), whatever the server allows
                    assert got == {"closed": 1006, "reason": ""}, got
                    assert any("LOCAL_NETWORK_ACCESS" in e for e in web_app.errors), web_app.errors
                assert web_app.page.evaluate(OPEN_PLAIN_WS) == "SecurityError"  # ws:// elsewhere: mixed content
        clean(page)
        shot(page, "session-screen-foxglove")
        assert api.post(f"/api/sessions/{sid}/stop").status_code == 200
        wait_until(page, "window.cuffguardView.ended", 60)
        assert page.page.locator("#foxglove-panel").is_hidden()  # its log now: nothing live to connect to


def test_the_plan_of_a_session_its_phases_and_the_sessions_own(
    page: Page, server: ServerProcess, api: httpx.Client, patient_with_maps: tuple[dict, dict]
) -> None:
    patient, _ = patient_with_maps
    assert api.put(f"/api/patients/{patient['id']}/threshold", json={"overall_percent": 2.4}).status_code == 200
    made = api.post("/api/plans", json={"name": "Cuff repair, 26 weeks", "patient_id": patient["id"],
                                        "duration_s": 3600.0, "phases": PHASES})  # fmt: skip
    assert made.status_code == 201, made.text
    plan = made.json()
    body = {**BUSY, "patient_id": patient["id"], "plan_id": plan["id"], "week_after_surgery": 7}
    body.pop("duration_s")  # the plan's
    with running_session(api, body) as sid:
        session = api.get(f"/api/sessions/{sid}").json()
        assert session["plan"]["phase"]["label"] == "early active" and session["foxglove_live"] is False
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        wait_until(page, SHOWN.format("plan-panel") + " && window.cuffguardView.plan", 60)
        assert page.page.locator("#plan-title").inner_text() == "Plan: Cuff repair, 26 weeks"
        assert "plan “Cuff repair, 26 weeks”" in page.page.locator("#title").inner_text()
        items = page.page.locator("#plan-phases li")
        assert items.count() == 3
        current = page.page.locator("#plan-phases li[aria-current='step']")
        assert current.count() == 1
        assert current.inner_text().startswith("▶ This session: Weeks 6\u201311 (early active)")
        assert "threshold 2.4 %" in current.inner_text() and "AR -60..60°" in current.inner_text()
        how = page.page.locator("#plan-how").inner_text()
        assert "Week 7 after surgery, as entered when the session was started." in how, how
        assert "free: all angles, 60 min" in page.page.locator("#plan-runs").inner_text()
        assert page.page.locator("#foxglove-panel").is_hidden()  # a server without --foxglove-live
        wait_until(page, "(window.cuffguardView.traces || {}).points > 12", 120)
        clean(page)
        shot(page, "session-screen-plan")

        changed = {k: plan[k] for k in ("name", "patient_id", "mode", "duration_s", "notes")}
        changed["phases"] = [{**p, "to_week": p["to_week"] + (1 if p["label"] == "strengthening" else 0)}
                             for p in PHASES[::2]]  # fmt: skip
        assert api.put(f"/api/plans/{plan['id']}", json=changed).status_code == 200
        page.page.reload()
        wait_until(page, "window.cuffguardView.plan && window.cuffguardView.plan.phases === 2", 60)
        assert page.page.locator("#plan-phases li[aria-current]").count() == 0
        how = page.page.locator("#plan-how").inner_text()
        assert "changed since: this session runs weeks 6\u201311 (early active), threshold 2.4 %" in how, how

        assert api.delete(f"/api/plans/{plan['id']}").status_code == 204
        page.page.reload()
        wait_until(page, "window.cuffguardView.plan && window.cuffguardView.plan.deleted", 60)
        current = page.page.locator("#plan-phases li[aria-current='step']")
        assert page.page.locator("#plan-phases li").count() == 1 and "early active" in current.inner_text()
        assert "deleted since" in page.page.locator("#plan-how").inner_text()

        made_user = api.post("/api/users", json={"username": PATIENT[0], "password": PATIENT[1], "role": "patient",
                                                 "patient_id": patient["id"]})  # fmt: skip
        assert made_user.status_code == 201, made_user.text
        with open_page(page.context.browser, enforce_csp=True, timeout_ms=120000) as own:
            own.page.goto(f"{server.url}/patient/{sid}")
            own.login(*PATIENT)
            wait_until(own, "window.cuffguardView && window.cuffguardView.messages > 5", 60)
            assert own.page.locator("#plan-panel").is_hidden() and own.page.locator("#foxglove-panel").is_hidden()
    assert wait_status(api, sid, ENDED)["foxglove_live"] is False
