#!/usr/bin/env bash
# Run cuffguard on its embedded default (sets itself up on first use): the session server on
# http://127.0.0.1:8000 (API docs at /docs) with its data in ./data and the demo patient ready.
# The first start creates the clinician account with a one-time password in data/initial-admin-password (the
# first login replaces it), or takes CUFFGUARD_ADMIN_PASSWORD (>= 15 characters, not a common one). Extra arguments go to `cuffguard serve` (e.g. --port 8080, --data DIR).
# `.venv/bin/cuffguard demo` shows the safety core and a simulated session without the server.
set -euo pipefail
cd "$(dirname "$0")/.."
CUFFGUARD_EXTRAS="" source scripts/setup.sh
exec .venv/bin/cuffguard serve "$@"
