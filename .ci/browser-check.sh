#!/usr/bin/env bash
# Renders the report.html of a small `magsonde run` and of `magsonde study`
# in headless Chromium, takes screenshots, and fails on a blank page, a
# missing figure or table, or any console message (the page has no script,
# so any message means something failed to load or parse). It also renders
# the reports of a scenario and a data file with hostile names (script and
# onerror tags) and fails if any element came from them or if they do not
# show as text. The shipped recorded experiment's report must show its verdict box in
# the first screen without scrolling sideways (1280x900 and 1024x768). The
# calibration certificate of data set 2 (--budget, --certificate) renders
# with its figures, budget tables, validation and conformity statement.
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
# Hostile names: a scenario whose name and description hold script and
# event-handler tags, and a data file whose name does; their reports must
# run nothing and show those strings as text.
hostile='<script>alert(1)</script> <img src=x onerror=alert(2)>'
sed -e "s|^description = .*|description = \"$hostile\"|" \
    -e "s|^name = .*|name = \"x<script>alert(4)</script>\"|" \
    scenarios/example.toml > "$out/hostile.toml"
"$bin" run "$out/hostile.toml" --trials 20 --quiet --out "$out/hostile-run" >/dev/null
bad_csv="$out/<img src=x onerror=alert(3)>.csv"
cp scenarios/data/arl-mr-524-table-2.csv "$bad_csv"
"$bin" calibrate "$bad_csv" --sensor inclined --plots "$out/hostile-cal" >/dev/null
# The shipped recorded experiment: its report opens with the verdict box.
"$bin" calibrate scenarios/recorded/rolloff-*hz.csv --sensor inclined --name rolloff \
  --plots "$out/recorded" >/dev/null
# The calibration certificate of data set 2 with the example budget.
"$bin" calibrate scenarios/data/arl-mr-524-table-2.csv --sensor inclined --outliers-average manual:3,4 \
  --budget scenarios/budget/example.toml --certificate "$out/cert" >/dev/null

flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
       --disable-background-networking --disable-component-update --disable-sync
       --enable-logging=stderr --v=0)
status=0
for page in run study hostile-run hostile-cal recorded cert; do
  html="$out/$page/report.html"
  [ "$page" = cert ] && html="$out/cert/certificate.html"
  # Chromium itself sometimes crashes here (a segmentation fault, exit 139):
  # then the screenshot is taken once more; any other outcome is judged as is.
  for try in 1 2; do
    profile=$(mktemp -d)
    code=0
    timeout 120 "$browser" "${flags[@]}" --user-data-dir="$profile" --window-size=1280,2000 \
      --screenshot="$out/$page.png" "file://$html" 2>"$out/$page.log" >/dev/null || code=$?
    if [ "$code" -le 128 ] || [ "$try" = 2 ]; then break; fi
    echo "== $page: the browser crashed (exit $code); taking the screenshot again"
  done
  profile=$(mktemp -d)
  timeout 120 "$browser" "${flags[@]}" --user-data-dir="$profile" --dump-dom "file://$html" \
    >"$out/$page.dom.html" 2>>"$out/$page.log" || true
  size=$(stat -c %s "$out/$page.png" 2>/dev/null || echo 0)
  imgs=$(grep -o '<img ' "$out/$page.dom.html" | wc -l || true)
  cells=$(grep -oE '<td[ >]' "$out/$page.dom.html" | wc -l || true)
  console=$(grep -c 'CONSOLE' "$out/$page.log" || true)
  echo "== $page: screenshot $size bytes, $imgs images, $cells table cells, $console console messages"
  # A blank 1280x2000 page compresses to a few kB; a rendered report is far larger.
  if [ "$size" -lt 50000 ]; then echo "FAIL $page: blank or missing screenshot"; status=1; fi
  if [ "$imgs" -lt 1 ]; then echo "FAIL $page: no figure in the rendered page"; status=1; fi
  if [ "$page" != hostile-cal ] && [ "$cells" -lt 10 ]; then echo "FAIL $page: no table in the rendered page"; status=1; fi
  if [ "$console" -ne 0 ]; then echo "FAIL $page: console messages:"; grep CONSOLE "$out/$page.log"; status=1; fi
  # No element from a user's string: no script but the results' JSON block,
  # no image that is not an embedded figure, and the strings shown as text.
  perl -0pe 's{<script type="application/json" id="magsonde-results">.*?</script>}{RESULTS}s' \
    "$out/$page.dom.html" > "$out/$page.body.html"
  scripts=$(grep -o '<script' "$out/$page.body.html" | wc -l || true)
  if [ "$scripts" -ne 0 ] || ! grep -q RESULTS "$out/$page.body.html"; then
    echo "FAIL $page: $scripts script elements besides the results' JSON"; status=1
  fi
  if grep -o '<img [^>]*>' "$out/$page.body.html" | grep -qv 'src="data:'; then
    echo "FAIL $page: an image that is not an embedded figure"; status=1
  fi
  case $page in
    hostile-run)
      grep -q '&lt;script&gt;alert(1)&lt;/script&gt; &lt;img src=x onerror=alert(2)&gt;' "$out/$page.dom.html" \
        || { echo "FAIL $page: the description is not shown as text"; status=1; } ;;
    hostile-cal)
      grep -q '&lt;img src=x onerror=alert(3)&gt;' "$out/$page.dom.html" \
        || { echo "FAIL $page: the file name is not shown as text"; status=1; } ;;
    cert)
      for want in 'Uncertainty budget' 'Validation by the Monte Carlo method' 'Statement of conformity'; do
        grep -q "$want" "$out/$page.dom.html" || { echo "FAIL cert: no '$want' section"; status=1; }
      done ;;
  esac
done
# The verdict of the recorded report is visible in the first screen, without scrolling
# sideways: the box (its border colour, #3a7) lies inside a 1280x900 and a 1024x768
# window, and it holds the verdict's text.
for size in 1280,900 1024,768; do
  profile=$(mktemp -d)
  shot="$out/recorded-$size.png"
  timeout 120 "$browser" "${flags[@]}" --user-data-dir="$profile" --window-size=$size \
    --hide-scrollbars --screenshot="$shot" "file://$out/recorded/report.html" 2>>"$out/recorded.log" >/dev/null || true
  read -r x0 y0 x1 y1 w h < <(python3 .ci/png_box.py "$shot" 33aa77 12)
  echo "== recorded at $size: verdict box $x0 $y0 $x1 $y1 in $w x $h"
  if [ "$x0" = none ] || [ "$x1" -ge "$w" ] || [ "$y0" -ge "$h" ]; then
    echo "FAIL recorded: the verdict box is not inside the first screen at $size"; status=1
  fi
done
grep -q '<blockquote>' "$out/recorded.dom.html" && grep -q 'Verdict: ROLLOFF' "$out/recorded.dom.html" \
  || { echo "FAIL recorded: no verdict box in the page"; status=1; }
[ $status = 0 ] && echo "browser-check OK: screenshots in $out/run.png, $out/study.png and $out/recorded-1280,900.png"
exit $status
