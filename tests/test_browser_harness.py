"""The browser tests' own harness (tests/browser.py): requests leaving this machine are aborted and recorded, and
the page's requests to the server never wait for the test's Python thread (a test that polls the API with
time.sleep must see the effect of a click it made before)."""

from __future__ import annotations

import time

from api_server import ServerProcess
from browser import Page, chromium  # noqa: F401  (a fixture; `page` is in conftest.py)

pytest_plugins = ("conftest_api",)


def test_a_request_to_the_server_goes_out_while_the_test_sleeps(page: Page, server: ServerProcess) -> None:
    page.page.goto(f"{server.url}/")
    marker = f"/api/options?harness={time.monotonic_ns()}"
    page.page.evaluate(f"() => {{ setTimeout(() => fetch('{marker}'), 300); }}")  # after evaluate returns
    deadline = time.monotonic() + 10
    while not any(marker in line for line in server.lines):  # no Playwright call in this loop
        assert time.monotonic() < deadline, "the page's request waited for the test's thread"
        time.sleep(0.1)


def test_a_request_leaving_the_machine_is_aborted_and_recorded(page: Page, server: ServerProcess) -> None:
    page.page.goto(f"{server.url}/")
    failed = page.page.evaluate("() => fetch('https://example.com/x.js').then(() => false, () => true)")
    assert failed and page.external == ["https://example.com/x.js"]
