#!/usr/bin/env bash
# Runs every command of docs/guide.md as a new user would, in a fresh clone:
#   git clone <repo> /tmp/clone && bash /tmp/clone/.ci/guide-check.sh
# Not part of .ci/run (it needs a release build); exits non-zero at the first
# command that fails or output that is missing.
set -x
cd "$(dirname "$0")/.."
unset CARGO_TARGET_DIR
cargo run --release || exit 11
test -f out/report.md || exit 12
cargo run --release -- run scenarios/rolloff-sweep.toml --out out/rolloff > /tmp/g-rolloff.txt || exit 13
test -f out/rolloff/figures/sweep-ratio.png || exit 14
cargo run --release -- run out/rolloff/scenario.resolved.toml --out out/rolloff2 --quiet > /dev/null || exit 15
cmp out/rolloff/summary.json out/rolloff2/summary.json || echo "NOTE: resolved rerun summary differs (scenario name/path?)"
cargo run --release -- plot out/rolloff --log-y || exit 16
mkdir -p my
sed -n '/^```toml$/,/^```$/p' docs/guide.md | sed '1d;$d' > my/fluxgate.toml
cargo run --release -- run my/fluxgate.toml --out out/fluxgate --quiet > /tmp/g-flux.txt || exit 17
cargo run --release -- calibrate scenarios/data/arl-mr-524-table-2.csv --sensor inclined --mount-deg 75 --field 0.46 --outliers-average manual:3,4 --plots out/ds2 > /tmp/g-ds2.txt || exit 18
test -f out/ds2/arl-mr-524-table-2-average-fit.png || exit 19
test -f out/ds2/arl-mr-524-table-2-average-residuals-obs.png || exit 20
cargo run --release -- simulate scenarios/example.toml --out out/example --plots out/example/figures || exit 21
cargo run --release -- calibrate out/example/records.csv --sensor inclined --reduce sine3 --plots out/example-cal > /tmp/g-ex.txt || exit 22
cargo run --release -- run scenarios/rolloff-sweep.toml --out out/rolloff --quiet > /dev/null || exit 23
cargo run --release -- study --out out/study || exit 24
test -f out/study/hypotheses/frequency-rolloff/figures/sweep-ratio.png || exit 25
test -f out/study/hypotheses/frequency-mount/figures/sweep-ratio.png || exit 26
test -f out/study/frequency/phase-lag.png || exit 27
grep -F "Fitted cutoff (sine3): fc = 15.991 ± 0.003 Hz" out/study/report.md || exit 28
cargo run --release -- run scenarios/discrepancy/b-mount-error.toml --out out/b > /dev/null || exit 29
mkdir -p out/recorded
for f in 2 5 10 20; do
  sed "s/^spin_hz = .*/spin_hz = $f/" scenarios/recorded/rolloff.toml > out/recorded/rolloff-$f.toml || exit 30
  cargo run --release -- simulate out/recorded/rolloff-$f.toml --out out/recorded/$f || exit 31
  cmp out/recorded/$f/records.csv scenarios/recorded/rolloff-${f}hz.csv || exit 32
done
cargo run --release -- calibrate scenarios/recorded/rolloff-*hz.csv --sensor inclined \
    --name rolloff --plots out/recorded/figures > /tmp/g-rec.txt || exit 33
test -f out/recorded/figures/rolloff-ratio-vs-f.png || exit 40
test -f out/recorded/figures/rolloff-ratio-vs-f-first-order.png || exit 41
test -f out/recorded/figures/rolloff-phase-vs-f.png || exit 42
test -f out/recorded/figures/rolloff-amplitude-by-rate.png || exit 43
grep -F "Verdict: ROLLOFF (model first_order; evidence both)" /tmp/g-rec.txt || exit 34
grep -F "cutoff fc = 15.8601 Hz, 95 % interval [15.6832, 16.0411] Hz" /tmp/g-rec.txt || exit 35
cargo run --release -- calibrate scenarios/recorded/rolloff-10hz.csv --sensor inclined > /tmp/g-rec1.txt || exit 36
grep -F "Verdict: UNDECIDED" /tmp/g-rec1.txt || exit 37
cargo run --release -- calibrate --manifest crates/magsonde-study/tests/data/rec_rolloff_lab/runs.csv --columns output=adc --sensor inclined > /tmp/g-lab.txt || exit 38
grep -F "cutoff fc = 16.0465 Hz, 95 % interval [15.9437, 16.1506] Hz" /tmp/g-lab.txt || exit 39
python3 tests/reference/recording.py --fc 15 --delay-ms 2 --seed 1 --out out/rec-delay || exit 44
cargo run --release -- calibrate out/rec-delay/all.csv --sensor inclined --latency 0 > /tmp/g-delay.txt || exit 45
grep -F "Verdict: MISFIT" /tmp/g-delay.txt || exit 46
echo ALL-OK
