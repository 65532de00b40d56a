"""Automated accessibility checks in the browser tests: axe-core (Deque's engine, the one browsers' own audits
build on), installed from the npm registry at test time into .cache/axe-core (never copied into the project),
injected into a page before its own scripts, run on the page as the user sees it. One worker installs it at a time
(tests/cache_lock.py).

`axe_source` is a session fixture: the engine's code, or a skip (a failure under CUFFGUARD_REQUIRE_BROWSER, as
for Chromium) when npm or the registry is not reachable. `serious_violations(page)` gives the rules broken at
impact "serious" or "critical", each with the elements that break it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest
from cache_lock import cache_lock

AXE_VERSION = "4.14.1"  # npm's axe-core; bump it with a look at its changelog's new rules
CACHE = Path(__file__).resolve().parents[1] / ".cache" / "axe-core"


@pytest.fixture(scope="session")
def axe_source() -> str:
    script = CACHE / "node_modules" / "axe-core" / "axe.min.js"
    with cache_lock(CACHE):  # one install at a time (pytest-xdist workers); the others find it done
        if not script.is_file():
            npm = shutil.which("npm")
            if npm is None:
                _unavailable("no npm to install axe-core from the registry (apt-get install npm)")
            CACHE.mkdir(parents=True, exist_ok=True)
            done = subprocess.run(
                [npm, "install", "--no-audit", "--no-fund", "--silent", "--prefix", str(CACHE),
                 f"axe-core@{AXE_VERSION}"], capture_output=True, text=True, timeout=300,
            )  # fmt: skip
            if done.returncode != 0 or not script.is_file():
                _unavailable(f"npm install axe-core@{AXE_VERSION} failed: {done.stderr.strip()[-400:]}")
        return script.read_text(encoding="utf-8")


def _unavailable(message: str) -> None:
    if os.environ.get("CUFFGUARD_REQUIRE_BROWSER"):
        pytest.fail(message)
    pytest.skip(message)


def inject(page: Any, axe_source: str) -> None:
    """Make axe-core part of every document the page loads (before the page's own scripts; a page's
    Content-Security-Policy does not apply to it)."""
    page.add_init_script(script=axe_source)


def serious_violations(page: Any) -> list[str]:
    """The rules of WCAG 2.x A/AA and best practice that the current document breaks at impact serious or
    critical: "rule-id: help (selectors of up to 5 elements)"."""
    result = page.evaluate(
        "() => axe.run(document, {resultTypes: ['violations'],"
        " runOnly: {type: 'tag', values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa', 'best-practice']}})"
    )
    out = []
    for v in result["violations"]:
        if v["impact"] in ("serious", "critical"):
            where = ", ".join(" ".join(node["target"]) for node in v["nodes"][:5])
            out.append(f"{v['id']}: {v['help']} ({where})")
    return out
