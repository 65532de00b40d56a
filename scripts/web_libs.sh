# Sourced by scripts/setup.sh: the browser libraries the pages use, from the npm registry into .cache/web-libs
# (never into the repository; the server serves them under /web-libs/, app/api/routes/web_libs.py).
# uPlot draws the clinician's live traces on the session screen. Idempotent: installs only a missing or other
# version. Needs npm: installed from Debian with apt-get when running as root and none is found; elsewhere the
# session screen goes on without the traces and says why.
UPLOT_VERSION="1.6.32"  # npm's uplot; bump it with a look at its changelog
web_libs=".cache/web-libs"
if ! grep -qs "\"version\": \"$UPLOT_VERSION\"" "$web_libs/node_modules/uplot/package.json"; then
    if ! command -v npm >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "setup: installing npm (apt-get) for the browser libraries"
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq npm >/dev/null
    fi
    if command -v npm >/dev/null; then
        echo "setup: installing uPlot $UPLOT_VERSION from the npm registry into $web_libs"
        mkdir -p "$web_libs"
        npm install --no-audit --no-fund --silent --prefix "$web_libs" "uplot@$UPLOT_VERSION" \
            || echo "setup: npm could not install uPlot: the session screen will show no live traces" >&2
    else
        echo "setup: no npm (apt-get install npm): the session screen will show no live traces" >&2
    fi
fi
