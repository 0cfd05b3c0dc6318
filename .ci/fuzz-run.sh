#!/usr/bin/env bash
# Builds the cargo-fuzz targets and runs each for a fixed time:
#   bash .ci/fuzz-run.sh SECONDS [TARGET ...]      (default: every target)
# Corpora live outside the repository (FUZZ_CORPUS, default
# /tmp/magsonde-fuzz-corpus), seeded from scenarios/ and tests/bad_inputs/.
# Prints one line per target: executions, seconds, and whether libFuzzer
# reported a finding (a crash, a timeout, an out-of-memory). Exits 1 if any
# target found something; the input is in fuzz/artifacts/TARGET/.
# Needs cargo-fuzz (`cargo install cargo-fuzz`); the nightly-only flags work
# on stable with RUSTC_BOOTSTRAP=1. Not part of .ci/run (it takes
# SECONDS per target); .ci/run only builds the targets. docs/reliability.md.
set -uo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
secs=${1:?usage: bash .ci/fuzz-run.sh SECONDS [TARGET ...]}
shift
corpus=${FUZZ_CORPUS:-/tmp/magsonde-fuzz-corpus}
target_dir=${FUZZ_TARGET_DIR:-$repo/target/fuzz}
cd "$repo/fuzz" || exit 3
export RUSTC_BOOTSTRAP=1
cargo fuzz build -O --target-dir "$target_dir" >/dev/null 2>&1 \
    || { echo "fuzz-run: cargo fuzz build failed" >&2; exit 3; }
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || mapfile -t targets < <(cargo fuzz list)
seed() {
    mkdir -p "$corpus/$1"
    case $1 in
        scenario_parse) cp "$repo"/scenarios/*.toml "$repo"/scenarios/*/*.toml "$corpus/$1/" ;;
        table_parse|lab_parse)
            cp "$repo"/scenarios/data/*.csv "$corpus/$1/"
            cp "$repo"/tests/bad_inputs/*.csv "$corpus/$1/" 2>/dev/null ;;
        manifest_parse) find "$repo/scenarios/recorded" -type f -exec cp {} "$corpus/$1/" \; ;;
    esac
    true
}
status=0
for t in "${targets[@]}"; do
    seed "$t"
    log="$corpus/$t.log"
    cargo fuzz run -O --target-dir "$target_dir" "$t" "$corpus/$t" -- \
        -max_total_time="$secs" -print_final_stats=1 >"$log" 2>&1
    rc=$?
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    time=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -n 1)
    if [[ $rc -eq 0 ]]; then
        echo "fuzz-run: $t: ${runs:-?} executions in ${time:-?} s, no finding"
    else
        echo "fuzz-run: $t: FINDING (exit $rc), see $log and fuzz/artifacts/$t/"
        grep -m 5 -E "panicked|ERROR|SUMMARY" "$log"
        status=1
    fi
done
exit $status
