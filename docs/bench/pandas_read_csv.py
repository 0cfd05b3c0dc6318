#!/usr/bin/env python3
"""Time pandas.read_csv on the recorded-data benchmark's files (issue 25).

The yardstick of `magsonde bench recorded` (docs/performance.md, "Recorded
data"): `magsonde calibrate` should read, reduce and fit a recording at least
as fast as pandas only reads it. This times `pandas.read_csv(path)` with its
defaults (the C parser) on DIR/recording.csv and, with --manifest, on every
data file of DIR/runs/runs.csv in turn, each as the best of --repeat rounds,
and prints MB/s (10^6 bytes per second of wall time).

    magsonde bench recorded --mb 300 --dir out/bench-recorded
    python3 docs/bench/pandas_read_csv.py out/bench-recorded --repeat 3 --manifest

Without pandas it says so and exits 0 (nothing to compare with).
"""

import argparse
import csv
import json
import os
import sys
import time


def best_of(repeat, fn):
    """The best wall time (s) of `repeat` calls of fn()."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def data_files(dir_):
    """The data files of the run sheet DIR/runs/runs.csv, in its order."""
    runs = os.path.join(dir_, "runs")
    with open(os.path.join(runs, "runs.csv"), newline="") as f:
        return [os.path.join(runs, row["file"]) for row in csv.DictReader(f)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", help="the folder of `magsonde bench recorded --dir`")
    ap.add_argument("--repeat", type=int, default=3, help="rounds; the best is reported")
    ap.add_argument("--manifest", action="store_true", help="also read the run sheet's data files")
    ap.add_argument("--json", action="store_true", help="print JSON instead of text")
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error("--repeat: expected at least 1")
    try:
        import pandas as pd
    except ImportError:
        print("pandas is not installed: nothing to compare with (pip install pandas)")
        return 0
    recording = os.path.join(args.dir, "recording.csv")
    if not os.path.isfile(recording):
        print(f"{recording}: no such file; write it with "
              f"`magsonde bench recorded --dir {args.dir}`", file=sys.stderr)
        return 2
    cases = [("recording.csv", [recording])]
    if args.manifest:
        cases.append(("manifest", data_files(args.dir)))
    results = []
    for name, paths in cases:
        size = sum(os.path.getsize(p) for p in paths)
        rows = sum(len(pd.read_csv(p)) for p in paths)  # warm the page cache
        wall = best_of(args.repeat, lambda: [pd.read_csv(p) for p in paths])
        results.append({"input": name, "files": len(paths), "bytes": size, "rows": rows,
                        "wall_s": wall, "mb_per_s": size * 1e-6 / wall})
    if args.json:
        print(json.dumps({"pandas": pd.__version__, "repeat": args.repeat,
                          "cases": results}, indent=2))
        return 0
    print(f"pandas {pd.__version__} read_csv, best of {args.repeat}")
    print(f"{'input':<15} {'files':>6} {'MB':>9} {'rows':>10} {'wall s':>9} {'MB/s':>9}")
    for r in results:
        print(f"{r['input']:<15} {r['files']:>6} {r['bytes'] * 1e-6:>9.1f} {r['rows']:>10} "
              f"{r['wall_s']:>9.3f} {r['mb_per_s']:>9.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
