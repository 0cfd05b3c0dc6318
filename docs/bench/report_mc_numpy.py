#!/usr/bin/env python3
"""The report-mc workload (scenarios/bench/report-mc.toml) written in
vectorised NumPy/SciPy, independently of magsonde's code: the comparison
program of docs/performance.md.

    python3 docs/bench/report_mc_numpy.py [TRIALS] [BATCH]

Per trial: twelve records (the angles of ARL-MR-524 Table 2), each with a
uniformly random roll phase, 500 warm-up and 1000 kept samples at
fs = 1000 Hz, f_spin = 10 Hz; x = b + Sf|M|cos(th2)cos(thm) +
Sf|M|sin(th2)sin(thm)sin(phi0 + w(n - 500)); the matched first-order
low-pass y[n] = a y[n-1] + (1 - a) x[n], a = exp(-2 pi fc/fs), fc = 16 Hz,
y[-1] = the DC level (scipy.signal.lfilter); white noise sigma = 0.5 after
the filter on the kept samples; round half away from zero, clip to
[0, 255]; mean and (max - min)/2 per record; the two least-squares slopes,
Sf_avg = slope(mean vs cos thm)/(|M| cos th2) and Sf_amp = slope((max -
min)/2 vs |sin thm|)/(|M| sin th2), and their ratio. The random numbers are
NumPy's PCG64 (default_rng), not magsonde's streams, so single trials
differ; the means agree within the Monte Carlo error.

Prints the ns per simulated sample (warm-up included; best of three
rounds), the trials per second and the mean and standard deviation of
Sf_avg, Sf_amp and the ratio.
"""

import sys
import time

import numpy as np
from scipy.signal import lfilter

FIELD, MOUNT_DEG, SF, BIAS = 0.46, 75.0, 82.0, 88.77
ANGLES_DEG = np.array(
    [180.0, 0.0, 180.0, 0.0, 343.7, 17.4, 238.8, 256.6, 190.1, 196.8, 214.1, 14.6]
)
FS, SPIN, FC, SIGMA = 1000.0, 10.0, 16.0, 0.5
WARMUP, KEPT = 500, 1000


def batch(rng, trials):
    """(Sf_avg, Sf_amp) of `trials` trials."""
    th2 = np.radians(MOUNT_DEG)
    thm = np.radians(ANGLES_DEG)
    dc = BIAS + SF * FIELD * np.cos(th2) * np.cos(thm)  # (12,)
    amp = SF * FIELD * np.sin(th2) * np.sin(thm)
    n_rec = trials * len(thm)
    phi0 = rng.random(n_rec) * 2.0 * np.pi
    n = np.arange(WARMUP + KEPT) - WARMUP
    w = 2.0 * np.pi * SPIN / FS
    dcs = np.tile(dc, trials)
    x = dcs[:, None] + np.tile(amp, trials)[:, None] * np.sin(phi0[:, None] + w * n[None, :])
    a = np.exp(-2.0 * np.pi * FC / FS)
    y, _ = lfilter([1.0 - a], [1.0, -a], x, axis=1, zi=(a * dcs)[:, None])
    v = y[:, WARMUP:] + SIGMA * rng.standard_normal((n_rec, KEPT))
    q = np.clip(np.copysign(np.floor(np.abs(v) + 0.5), v), 0.0, 255.0)
    mean = q.mean(axis=1).reshape(trials, -1)
    half = (0.5 * (q.max(axis=1) - q.min(axis=1))).reshape(trials, -1)

    def slope(xs, ys):
        xc = xs - xs.mean()
        return (ys - ys.mean(axis=1, keepdims=True)) @ xc / (xc @ xc)

    sf_avg = slope(np.cos(thm), mean) / (FIELD * np.cos(th2))
    sf_amp = slope(np.abs(np.sin(thm)), half) / (FIELD * np.sin(th2))
    return sf_avg, sf_amp


def main():
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    size = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    best = float("inf")
    for _ in range(3):
        rng = np.random.default_rng(8)
        t0 = time.perf_counter()
        out = [batch(rng, min(size, trials - i)) for i in range(0, trials, size)]
        best = min(best, time.perf_counter() - t0)
    sf_avg = np.concatenate([o[0] for o in out])
    sf_amp = np.concatenate([o[1] for o in out])
    ratio = sf_amp / sf_avg
    samples = trials * len(ANGLES_DEG) * (WARMUP + KEPT)
    print(f"numpy {np.__version__}, scipy: {trials} trials in batches of {size}")
    print(f"ns per simulated sample: {best * 1e9 / samples:.2f}")
    print(f"trials/s: {trials / best:.0f}")
    for name, v in [("sf_average", sf_avg), ("sf_amplitude", sf_amp), ("ratio", ratio)]:
        print(f"{name}: mean {v.mean():.5f}, sd {v.std(ddof=1):.5f}, "
              f"se of the mean {v.std(ddof=1) / np.sqrt(len(v)):.5f}")


if __name__ == "__main__":
    main()
