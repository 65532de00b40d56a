#!/usr/bin/env bash
# Run all of cuffguard's checks (sets itself up on first use): lint, format, types, tests.
# Extra arguments go to pytest, in both of its passes (e.g. -k zones, -x, tests/test_zones.py, -m "not slow").
# pytest runs in two passes: every test not marked exclusive_cpu on 2 workers (pytest-xdist, one test file per
# worker at a time), then the exclusive_cpu tests (real-time sessions, wall-clock bounds: tests/conftest.py)
# serially, with the cores to themselves. Both passes run even if the first fails; a pass that selects no test is
# no failure (but none in either is pytest's exit 5). CUFFGUARD_TEST_WORKERS=N sets the first pass's workers; 0 or 1: one serial pass of every test (for
# debugging: a plain pytest run, where a breakpoint or -s works as usual).
set -euo pipefail
cd "$(dirname "$0")/.."
workers="${CUFFGUARD_TEST_WORKERS:-2}"
if ! [[ "$workers" =~ ^[0-9]+$ ]]; then
    echo "CUFFGUARD_TEST_WORKERS is a number of workers (0 or 1: one serial pass), not '$workers'" >&2
    exit 2
fi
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

# The caller's marker expression (-m EXPR or -mEXPR) is combined with each pass's own.
args=()
user_m=""
while [ $# -gt 0 ]; do
    case "$1" in
        -m) user_m="${2:?-m needs a marker expression}"; shift 2 ;;
        -m*) user_m="${1#-m}"; shift ;;
        *) args+=("$1"); shift ;;
    esac
done
markers() {  # markers EXPR: the pass's marker expression and the caller's
    if [ -n "$user_m" ]; then echo "($user_m) and ($1)"; else echo "$1"; fi
}
results="artifacts/test-results"  # each pass's JUnit XML (every test's outcome and seconds; git-ignored)
rm -rf "$results"
failed=0 ran=0
run_pass() {  # run_pass NAME PYTEST-ARGS...: one pytest run; its exit 5 (no test selected) is no failure
    local name="$1" start=$SECONDS rc=0
    shift
    echo "== pytest: $name"
    .venv/bin/python -m pytest --durations=15 --junit-xml="$results/$(echo "$name" | tr -c 'a-z0-9\n' '_').xml" "$@" \
        || rc=$?
    echo "== pytest: $name: exit $rc after $((SECONDS - start)) s"
    if [ "$rc" -ne 5 ]; then ran=1; fi
    if [ "$rc" -ne 0 ] && [ "$rc" -ne 5 ]; then failed=1; fi
}
if [ "$workers" -le 1 ]; then
    if [ -n "$user_m" ]; then args+=(-m "$user_m"); fi
    run_pass "serial" ${args[@]+"${args[@]}"}
else
    run_pass "parallel, $workers workers" -n "$workers" --dist loadfile -m "$(markers "not exclusive_cpu")" \
        ${args[@]+"${args[@]}"}
    run_pass "exclusive_cpu, serial" -m "$(markers "exclusive_cpu")" ${args[@]+"${args[@]}"}
fi
# Both passes' counts on one closing line (from their JUnit XML)
.venv/bin/python - "$results" <<'PY'
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

n = dict.fromkeys(("tests", "failures", "errors", "skipped"), 0)
for path in Path(sys.argv[1]).glob("*.xml"):
    for suite in ET.parse(path).getroot().iter("testsuite"):
        for key in n:
            n[key] += int(suite.get(key, 0))
passed = n["tests"] - n["failures"] - n["errors"] - n["skipped"]
errors = f" ({n['errors']} of them errors)" if n["errors"] else ""
print(f"pytest: {passed} passed, {n['failures'] + n['errors']} failed, {n['skipped']} skipped{errors}")
PY
if [ "$ran" = 0 ]; then exit 5; fi  # no pass selected a test: as pytest says it
exit "$failed"
