#!/usr/bin/env bash
# Rounds of the recorded-data benchmark interleaved with rounds of pandas' read_csv on the
# same files, so that a burst of load on a shared machine hits both alike; prints the best
# wall time of each case (docs/performance.md, "Recorded data").
#
#   docs/bench/recorded_vs_pandas.sh MAGSONDE DIR MB [ROUNDS] [PYTHON]
#
# MAGSONDE is the binary to time, DIR the benchmark's folder (written on the first round
# if it does not hold the files for MB), ROUNDS 5 by default, PYTHON one with pandas
# (python3 by default). Each round is `MAGSONDE bench recorded --mb MB --dir DIR
# --repeat 1`, then `PYTHON docs/bench/pandas_read_csv.py DIR --repeat 1 --manifest`.
set -euo pipefail
if [ $# -lt 3 ]; then
  sed -n '2,11p' "$0" >&2
  exit 2
fi
bin=$1 dir=$2 mb=$3 rounds=${4:-5} python=${5:-python3}
here=$(cd "$(dirname "$0")" && pwd)
for round in $(seq "$rounds"); do
  # Case lines: the input's name, then threads (ours) or files (pandas), then MB and wall s.
  "$bin" bench recorded --mb "$mb" --dir "$dir" --repeat 1 |
    awk '$1 ~ /^(recording\.csv|manifest)$/ && $2 ~ /^[0-9]+$/ {print "calibrate", $1, $2 " thread(s)", $3, $4}'
  "$python" "$here/pandas_read_csv.py" "$dir" --repeat 1 --manifest |
    awk '$1 ~ /^(recording\.csv|manifest)$/ && $2 ~ /^[0-9]+$/ {print "read_csv", $1, "-", "-", $3, $5}'
done | awk '{
  key = $1 " " $2 " " $3 " " $4
  if (!(key in best) || $6 < best[key]) best[key] = $6
  mb[key] = $5; all[key] = all[key] " " $6
} END {
  for (k in best) printf "%-36s best %7.3f s %7.1f MB/s   rounds:%s\n", k, best[k], mb[k] / best[k], all[k]
}' | sort
