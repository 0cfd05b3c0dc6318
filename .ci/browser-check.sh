#!/usr/bin/env bash
# Renders the report.html of a small `magsonde run` and of `magsonde study`
# in headless Chromium, takes screenshots, and fails on a blank page, a
# missing figure or table, or any console message (the page has no script,
# so any message means something failed to load or parse).
#   bash .ci/browser-check.sh [OUT_DIR]     (default /tmp/magsonde-browser-check)
# Chromium comes from Debian's packages and is installed if missing; where
# it cannot be installed the check is skipped with a message (exit 0).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/magsonde-browser-check}
rm -rf "$out"; mkdir -p "$out"

browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "== browser-check: chromium not found, installing Debian's package"
  if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } >"$out/apt.log" 2>&1; then
    echo "SKIP browser-check: chromium cannot be installed here (see $out/apt.log)"
    exit 0
  fi
  browser=$(command -v chromium)
fi

cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/magsonde"
"$bin" run scenarios/rolloff-sweep.toml --trials 200 --quiet --out "$out/run" >/dev/null
"$bin" study --trials 10 --quiet --format svg --out "$out/study" >/dev/null

flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
       --disable-background-networking --disable-component-update --disable-sync
       --enable-logging=stderr --v=0)
status=0
for page in run study; do
  html="$out/$page/report.html"
  profile=$(mktemp -d)
  timeout 120 "$browser" "${flags[@]}" --user-data-dir="$profile" --window-size=1280,2000 \
    --screenshot="$out/$page.png" "file://$html" 2>"$out/$page.log" >/dev/null || true
  profile=$(mktemp -d)
  timeout 120 "$browser" "${flags[@]}" --user-data-dir="$profile" --dump-dom "file://$html" \
    >"$out/$page.dom.html" 2>>"$out/$page.log" || true
  size=$(stat -c %s "$out/$page.png" 2>/dev/null || echo 0)
  imgs=$(grep -o '<img ' "$out/$page.dom.html" | wc -l)
  cells=$(grep -o '<td>' "$out/$page.dom.html" | wc -l)
  console=$(grep -c 'CONSOLE' "$out/$page.log" || true)
  echo "== $page: screenshot $size bytes, $imgs images, $cells table cells, $console console messages"
  # A blank 1280x2000 page compresses to a few kB; a rendered report is far larger.
  if [ "$size" -lt 50000 ]; then echo "FAIL $page: blank or missing screenshot"; status=1; fi
  if [ "$imgs" -lt 1 ]; then echo "FAIL $page: no figure in the rendered page"; status=1; fi
  if [ "$cells" -lt 10 ]; then echo "FAIL $page: no table in the rendered page"; status=1; fi
  if [ "$console" -ne 0 ]; then echo "FAIL $page: console messages:"; grep CONSOLE "$out/$page.log"; status=1; fi
done
[ $status = 0 ] && echo "browser-check OK: screenshots in $out/run.png and $out/study.png"
exit $status
