#!/usr/bin/env python3
"""Coverage of `magsonde calibrate` on recordings of tests/reference/recording.py.

For each seed, writes a roll-off recording (first order, fc = 16 Hz) and a mount-error
recording (true mount 72°, nominal 75°), runs `magsonde calibrate FILE --sensor inclined
--json`, and counts the verdicts and how often the 95 % intervals (first_order's cutoff_hz,
constant's mount_deg) contain the truth.

    python3 tests/reference/recording_coverage.py --magsonde target/release/magsonde --seeds 101-250
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--magsonde", required=True)
    ap.add_argument("--seeds", default="101-150")
    ap.add_argument("--work", default=None)
    a = ap.parse_args()
    lo, hi = (int(x) for x in a.seeds.split("-"))
    work = a.work or tempfile.mkdtemp(prefix="magsonde-coverage-")
    cases = [("rolloff", ["--model", "rolloff", "--fc", "16"], "first_order", "cutoff_hz", 16.0),
             ("mount", ["--model", "mount", "--true-mount-deg", "72"], "constant", "mount_deg", 72.0)]
    for name, gen, model, param, truth in cases:
        verdicts, inside, est = {}, 0, []
        for seed in range(lo, hi + 1):
            out = os.path.join(work, f"{name}-{seed}")
            if not os.path.exists(os.path.join(out, "all.csv")):
                run([sys.executable, os.path.join(HERE, "recording.py"), *gen, "--seed", str(seed), "--out", out])
            d = json.loads(run([a.magsonde, "calibrate", os.path.join(out, "all.csv"), "--sensor", "inclined", "--json"]))
            f = d["frequency"]
            v = f["verdict"]["explanation"]
            verdicts[v] = verdicts.get(v, 0) + 1
            p = next(m for m in f["models"] if m["name"] == model)["params"][param]
            c = p["ci"]
            if c[0] is not None and c[1] is not None and c[0] < truth < c[1]:
                inside += 1
            if p["estimate"] is not None:
                est.append(p["estimate"])
        n = hi - lo + 1
        m = sum(est) / len(est)
        sd = (sum((e - m) ** 2 for e in est) / (len(est) - 1)) ** 0.5
        print(f"{name}: {n} seeds, verdicts {verdicts}, {param} 95 % interval covers {truth}: "
              f"{inside}/{n}; mean {m:.4f}, sd {sd:.4f}")


if __name__ == "__main__":
    main()
