#!/usr/bin/env bash
# Run all of cuffguard's checks (sets itself up on first use): lint, format, types, tests.
# Extra arguments go to pytest (e.g. -k zones, -x).
set -euo pipefail
cd "$(dirname "$0")/.."
CUFFGUARD_EXTRAS="dev" source scripts/setup.sh
# The browser tests need Chromium: installed from Debian where we may (root, apt-get); otherwise they skip.
if [ ! -x "${CUFFGUARD_CHROMIUM:-/usr/bin/chromium}" ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== installing chromium (apt-get) for the browser tests"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
# The accessibility checks install axe-core from the npm registry at test time (tests/accessibility.py): npm.
if ! command -v npm >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== installing npm (apt-get) for the accessibility checks"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq npm >/dev/null
fi
echo "== ruff check";        .venv/bin/ruff check .
echo "== ruff format";       .venv/bin/ruff format --check .
echo "== mypy";              .venv/bin/mypy
echo "== pytest";            .venv/bin/python -m pytest "$@"
