"""The pages pass the server's Content-Security-Policy in a real headless Chromium: the dashboard, the patient
view with the live 3D view (viser's client through the proxy, in its iframe) and the API docs. Every
`securitypolicyviolation` event of every frame is recorded, and Chromium's "Refused to ..." console errors too."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from api_server import ADMIN_PASSWORD, ServerProcess
from browser import Page, chromium, open_page  # noqa: F401  (a fixture)
from test_web import live_session  # noqa: F401  (a fixture)

pytest_plugins = ("conftest_api",)

RECORD = """
window.__cspViolations = [];
document.addEventListener("securitypolicyviolation", (e) => {
  const where = `${e.sourceFile}:${e.lineNumber}`;
  window.__cspViolations.push(`${e.effectiveDirective} blocked ${e.blockedURI || "inline"} at ${where}`);
});
"""


@pytest.fixture
def page(chromium: Any) -> Iterator[Page]:  # noqa: F811
    with open_page(chromium, enforce_csp=True, init_scripts=(RECORD,)) as p:  # in every frame, before its own
        yield p


def wait_until(page: Page, condition: str, timeout_s: float = 30.0) -> None:
    """Poll `condition` (JavaScript) with page.evaluate: wait_for_function evaluates a string, which the CSP
    forbids."""
    deadline = time.monotonic() + timeout_s
    while not page.page.evaluate(condition):
        if time.monotonic() > deadline:
            state = page.page.evaluate("JSON.stringify(window.cuffguardView || null)")[:300]
            raise AssertionError(f"not {condition!r} in {timeout_s} s: {state}, {page.errors}, {violations(page)}")
        time.sleep(0.1)


def violations(page: Page) -> list[str]:
    found = []
    for frame in page.page.frames:
        try:
            found += frame.evaluate("window.__cspViolations || []")
        except Exception as exc:  # a frame that went away
            found.append(f"(frame {frame.url} not readable: {exc})")
    found += [e for e in page.errors if "Content Security Policy" in e or "Refused to" in e]
    return found


def test_the_dashboard_passes_the_csp(page: Page, server: ServerProcess) -> None:
    answer = page.page.goto(f"{server.url}/")
    assert answer is not None and "script-src 'self'" in answer.headers["content-security-policy"]
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector("#patients tbody tr")
    page.page.goto(f"{server.url}/?patient=1")
    wait_until(page, "document.getElementById('zones-image').naturalWidth > 100")
    found = violations(page)
    assert found == [], "\n".join(found)


def test_the_api_docs_pass_the_csp(page: Page, server: ServerProcess) -> None:
    page.page.goto(f"{server.url}/docs")
    page.login("clinician", ADMIN_PASSWORD)
    page.page.wait_for_selector(".opblock", timeout=30000)
    page.page.locator(".opblock-summary").first.click()  # an operation opened: its parts drawn
    time.sleep(0.5)
    found = violations(page)
    assert found == [], "\n".join(found)


def test_the_patient_view_and_the_3d_view_pass_the_csp(
    page: Page,
    server: ServerProcess,
    api: httpx.Client,
    live_session: int,  # noqa: F811
) -> None:
    page.page.goto(f"{server.url}/patient/{live_session}")
    page.login("clinician", ADMIN_PASSWORD)
    wait_until(page, "window.cuffguardView && window.cuffguardView.messages > 5 && window.cuffguardView.frames > 5")
    page.page.get_by_role("button", name="Show the 3D view").click()
    try:
        page.page.frame_locator("#frame3d").locator("canvas").first.wait_for(timeout=30000)
    except Exception:
        raise AssertionError(f"no 3D view: {violations(page)} {page.errors}") from None
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and api.get("/api/viewer").json()["updates"] < 10:
        time.sleep(0.2)
    time.sleep(1.0)  # the scene drawn for a while
    assert any("/viewer/" in f.url for f in page.page.frames)
    policy = api.get(f"/api/sessions/{live_session}/viewer/").headers["content-security-policy"]
    assert "'sha256-" in policy and "'strict-dynamic'" in policy  # viser's inline script by its hash only
    found = violations(page)
    assert found == [], "\n".join(found)
