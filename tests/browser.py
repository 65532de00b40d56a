"""Headless Chromium for the browser tests (Debian's chromium, driven by Playwright), and helpers.

The tests skip, with the reason, where /usr/bin/chromium (or $CUFFGUARD_CHROMIUM) is absent; .ci/run and
scripts/test.sh install it (apt-get install chromium) where they can. Chromium gets the flags this machine's
closed network needs (no background networking), and every request that leaves 127.0.0.1 is aborted and
recorded, so a page that needs the internet fails its test.
The server's Content-Security-Policy allows no string evaluated as script, which Playwright's
wait_for_function(string) does: pages bypass it unless made with enforce_csp=True (tests/test_web_csp.py, which
waits by polling page.evaluate, and checks that no page breaks the policy).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path(os.environ.get("CUFFGUARD_CHROMIUM", "/usr/bin/chromium"))
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic",
         "--no-first-run", "--disable-component-update", "--disable-sync"]  # fmt: skip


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
        self.page.route("**/*", self._route)

    def _route(self, route: Any) -> None:
        url = route.request.url
        if url.startswith(("http://127.0.0.1", "ws://127.0.0.1", "data:", "blob:")):
            route.continue_()
        else:
            self.external.append(url)
            route.abort()

    def login(self, username: str, password: str) -> None:
        self.page.fill("#username", username)
        self.page.fill("#password", password)
        self.page.click("button[type=submit]")

    def close(self) -> None:
        self.context.close()
