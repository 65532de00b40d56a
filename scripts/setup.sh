# Sourced by scripts/run.sh and scripts/test.sh: make .venv (Python >= 3.11) and install cuffguard into it.
# Idempotent: it reinstalls only when pyproject.toml or the requested extras change, so a second run is fast
# and harmless. Usage: CUFFGUARD_EXTRAS="dev" source scripts/setup.sh
set -euo pipefail
PYTHON="${PYTHON:-python3}"
if ! "$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
    echo "cuffguard needs Python 3.11 or newer; '$PYTHON' is $("$PYTHON" --version 2>&1 || echo missing)." >&2
    echo "Set PYTHON=/path/to/python3.11 and run again." >&2
    exit 1
fi
if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv with $("$PYTHON" --version)"
    "$PYTHON" -m venv .venv
fi
extras="${CUFFGUARD_EXTRAS:-}"
spec="."
[ -n "$extras" ] && spec=".[$extras]"
hash="$(sha256sum pyproject.toml | cut -c1-16)"
stamp="$hash $extras"
installed="$(cat .venv/.cuffguard-installed 2>/dev/null || true)"
# up to date when installed from this pyproject.toml with these extras; with no extras asked, any will do
if [ "$installed" != "$stamp" ] && { [ -n "$extras" ] || [ "${installed%% *}" != "$hash" ]; }; then
    echo "setup: installing cuffguard ($spec) and its dependencies into .venv (first time: a few minutes)"
    .venv/bin/python -m pip install --quiet --upgrade pip
    .venv/bin/python -m pip install --quiet --editable "$spec"
    echo "$stamp" > .venv/.cuffguard-installed
fi
source scripts/web_libs.sh  # the browser libraries (npm registry)
