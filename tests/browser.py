"""Headless Chromium for the browser tests (Debian's chromium, driven by Playwright), and helpers.

The tests skip, with the reason, where /usr/bin/chromium (or $CUFFGUARD_CHROMIUM) is absent; .ci/run and
scripts/test.sh install it (apt-get install chromium) where they can. Chromium gets the flags this machine's
closed network needs (no background networking), and every request that leaves 127.0.0.1 is aborted and
recorded, so a page that needs the internet fails its test.
The server's Content-Security-Policy allows no string evaluated as script, which Playwright's
wait_for_function(string) does: pages bypass it unless made with enforce_csp=True (tests/test_web_csp.py, which
waits by polling page.evaluate, and checks that no page breaks the policy).
`page` is a fixture (made available to every test module by tests/conftest.py; it needs the module's `chromium`):
a fresh Page per test; a module that needs its pages made otherwise (the CSP enforced, scripts before the page's
own, a longer timeout) defines its own `page` with `open_page`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path(os.environ.get("CUFFGUARD_CHROMIUM", "/usr/bin/chromium"))
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic",
         "--no-first-run", "--disable-component-update", "--disable-sync"]  # fmt: skip


# any URL but this machine's (the server under test) and the page's own data: and blob: URLs
LEAVES_LOCALHOST = re.compile(r"^(?!(?:https?|wss?)://127\.0\.0\.1[:/]|data:|blob:)")

_shared: dict[str, Any] = {}


@pytest.fixture(scope="session")
def chromium() -> Iterator[Any]:
    if not CHROMIUM.is_file():
        message = f"no Chromium at {CHROMIUM}: install it (apt-get install chromium) for the browser tests"
        if os.environ.get("CUFFGUARD_REQUIRE_BROWSER"):
            pytest.fail(message)  # CI: a browser test that cannot run is a failure, not a skip
        pytest.skip(message)
    from playwright.sync_api import sync_playwright

    # Each test module that imports this fixture has its own session-scoped copy of it, and Playwright's sync API
    # cannot start twice in one thread: the modules share one browser, closed when the last of them is done.
    if not _shared:
        playwright = sync_playwright().start()
        _shared.update(playwright=playwright, browser=playwright.chromium.launch(executable_path=str(CHROMIUM),
                                                                                 args=FLAGS), users=0)  # fmt: skip
    _shared["users"] += 1
    try:
        yield _shared["browser"]
    finally:
        _shared["users"] -= 1
        if _shared["users"] == 0:
            _shared["browser"].close()
            _shared["playwright"].stop()
            _shared.clear()


class Page:
    """A fresh browser page that records page errors, console errors and requests leaving localhost."""

    def __init__(self, browser: Any, enforce_csp: bool = False) -> None:
        self.context = browser.new_context(viewport={"width": 1280, "height": 860}, bypass_csp=not enforce_csp)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.external: list[str] = []
        self.page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(f"console: {m.text}"))
        # Only requests that leave 127.0.0.1 are routed (matched by the regex in Playwright's driver): a routed
        # request waits for this Python handler, which the sync API runs only while the test is inside a Playwright
        # call. Routing every request made a click's fetch wait, unsent, while a test polled the API with
        # time.sleep (found: a Pause click in the browser had no effect for 10 s in CI).
        self.page.route(LEAVES_LOCALHOST, self._abort_external)

    def _abort_external(self, route: Any) -> None:
        self.external.append(route.request.url)
        route.abort()

    def login(self, username: str, password: str) -> None:
        self.page.fill("#username", username)
        self.page.fill("#password", password)
        self.page.click("button[type=submit]")

    def close(self) -> None:
        self.context.close()


@contextmanager
def open_page(browser: Any, enforce_csp: bool = False, init_scripts: tuple[str, ...] = (),
              timeout_ms: float | None = None) -> Iterator[Page]:  # fmt: skip
    """A fresh Page, closed at the end of the block. init_scripts: JavaScript run in every document before its own
    scripts (e.g. axe-core); timeout_ms: Playwright's default timeout for the page's waits (30 s unless given)."""
    p = Page(browser, enforce_csp=enforce_csp)
    try:
        for script in init_scripts:
            p.context.add_init_script(script=script)
        if timeout_ms is not None:
            p.context.set_default_timeout(timeout_ms)
        yield p
    finally:
        p.close()


@pytest.fixture
def page(chromium: Any) -> Iterator[Page]:
    """A fresh page (the CSP bypassed, Playwright's default timeouts), closed after the test."""
    with open_page(chromium) as p:
        yield p
