"""The patient view says when its data stops. A frozen control process sends no telemetry while the server keeps
the live socket open (it only flags the session `unresponsive`); before this test the screen went on showing the
last message's state ("Guiding you back to a safe pose", connection "live") for as long as the freeze lasted
(15 s checked by hand)."""

from __future__ import annotations

import os
import signal

import httpx
from api_server import ADMIN_PASSWORD, ServerProcess, running_session
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)
from test_api_sessions_faults import pid_of
from test_web import wait_view

pytest_plugins = ("conftest_api",)


def test_the_patient_view_says_when_the_telemetry_stops(page: Page, server: ServerProcess, api: httpx.Client) -> None:
    with running_session(api) as sid:
        page.page.goto(f"{server.url}/patient/{sid}")
        page.login("clinician", ADMIN_PASSWORD)
        # a control process takes a few seconds to start, tens on a loaded machine
        wait_view(page, "window.cuffguardView.messages > 20", timeout_s=90.0)
        pid = pid_of(server.data_dir, sid)
        os.kill(pid, signal.SIGSTOP)  # simulated time (running_session's BUSY): no deadline misses after it
        try:
            # 50 messages a second: the view says so within a second or two of the last one
            wait_view(page, "window.cuffguardView.stale && document.getElementById('banner').textContent"
                      ".startsWith('⚠ No data from the robot')", timeout_s=5.0)  # fmt: skip
            assert page.page.locator("#connection").inner_text() == "no data"
        finally:
            os.kill(pid, signal.SIGCONT)
        # the data again: the state it shows, live
        wait_view(page, "window.cuffguardView.stale === false && !document.getElementById('banner').textContent"
                  ".includes('No data')", timeout_s=10.0)  # fmt: skip
        assert page.page.locator("#connection").inner_text() == "live"
    assert page.external == [] and page.errors == []
