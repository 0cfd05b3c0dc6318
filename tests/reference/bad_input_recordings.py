#!/usr/bin/env python3
"""Writes the recordings of tests/bad_inputs/ that test issue 21's input checks (standard
library only; independent of magsonde).

Each record: a sensor at 75 deg to the spin axis, first-order roll-off fc (Hz),
    output = b + Sf|M| cos75 cos(th_m) + Sf|M| sin75 sin(th_m) G sin(2 pi f t + psi - phi)
with G = 1/sqrt(1 + (f/fc)^2), phi = atan(f/fc), white noise sigma, rounded to integers.

    python3 tests/reference/bad_input_recordings.py tests/bad_inputs
"""
import math
import random
import sys

ANGLES = [0, 45, 90, 135, 180, 225, 270, 315]


def record_rows(rng, rec, angle, f, times, bias=128.0, sf=180.0, fc=16.0, sigma=0.5,
                roll=False, spin_col=True, clip=None):
    g = 1.0 / math.sqrt(1.0 + (f / fc) ** 2)
    phi = math.atan(f / fc)
    psi = rng.uniform(0, 2 * math.pi)
    m = 0.46
    c = bias + sf * m * math.cos(math.radians(75)) * math.cos(math.radians(angle))
    a = sf * m * math.sin(math.radians(75)) * math.sin(math.radians(angle)) * g
    rows = []
    for t in times:
        y = round(c + a * math.sin(2 * math.pi * f * t + psi - phi) + rng.gauss(0, sigma))
        if clip is not None:
            y = min(max(y, clip[0]), clip[1])
        cells = [str(rec), str(angle)]
        if spin_col:
            cells.append(repr(f))
        cells += [f"{t:.6f}", str(y)]
        if roll:
            cells.append(f"{math.degrees(2 * math.pi * f * t + psi) % 360:.4f}")
        rows.append(",".join(cells))
    return rows


def uniform(fs, n):
    return [k / fs for k in range(n)]


def write(path, header, rows):
    with open(path, "w") as fh:
        fh.write(header + "\n" + "\n".join(rows) + "\n")


def multi_rate(rng, rates, spin_col, roll, angles=ANGLES, **kw):
    rows, rec = [], 0
    for f in rates:
        n = int(round(3 * 200.0 / f))
        for ang in angles:
            rows += record_rows(rng, rec, ang, f, uniform(200.0, n), spin_col=spin_col,
                                roll=roll, **kw)
            rec += 1
    return rows


def main():
    out = sys.argv[1]
    rng = random.Random(21)
    # 2, 5, 10, 20 Hz records without a spin_hz column: with and without a roll reference.
    write(f"{out}/rec_rates_nospin.csv", "record,angle_deg,t_s,output",
          multi_rate(rng, [2, 5, 10, 20], False, False))
    write(f"{out}/rec_rates_nospin_roll.csv", "record,angle_deg,t_s,output,roll_deg",
          multi_rate(rng, [2, 5, 10, 20], False, True))
    # Two sensors (other bias and scale factor) in two files at other rates.
    write(f"{out}/rec_sensor_a.csv", "record,angle_deg,spin_hz,t_s,output,roll_deg",
          multi_rate(rng, [4, 12], True, True))
    write(f"{out}/rec_sensor_b.csv", "record,angle_deg,spin_hz,t_s,output,roll_deg",
          multi_rate(rng, [6, 16], True, True, bias=100.0, sf=140.0))
    # The same sensor again at the rates of rec_sensor_a (record ids 0-15 in both files).
    write(f"{out}/rec_repeat_a.csv", "record,angle_deg,spin_hz,t_s,output,roll_deg",
          multi_rate(rng, [4, 12], True, True))
    # A bias near the top rail: the records at 60 and 300 deg clip at 255 (8 bits), the others
    # leave enough records for the amplitude line.
    write(f"{out}/rec_clipped_some.csv", "record,angle_deg,spin_hz,t_s,output,roll_deg",
          multi_rate(rng, [4, 12], True, True, angles=list(range(0, 360, 30)), bias=180.0,
                     clip=(0, 255)))
    # One rate, 1 kHz, jittered instants (20 us SD), 10 Hz.
    rows = []
    for rec, ang in enumerate(ANGLES):
        t = [k / 1000.0 + rng.gauss(0, 20e-6) for k in range(300)]
        rows += record_rows(rng, rec, ang, 10.0, t, fc=1e9)
    write(f"{out}/ser_jitter.csv", "record,angle_deg,spin_hz,t_s,output", rows)
    # 300 Hz sampling, timestamps quantized to the logger's 1 ms (steps of 3 and 4 ms).
    rows = []
    for rec, ang in enumerate(ANGLES):
        t = [math.floor(k / 300.0 * 1000.0) / 1000.0 for k in range(90)]
        rows += record_rows(rng, rec, ang, 10.0, t, fc=1e9)
    write(f"{out}/ser_quantized_t.csv", "record,angle_deg,spin_hz,t_s,output", rows)
    # 100 Hz with one late sample in record 2 (4 ms late: 0.4 of a step off the grid).
    rows = []
    for rec, ang in enumerate(ANGLES[:4]):
        t = uniform(100.0, 30)
        if rec == 2:
            t[10] += 0.004
        rows += record_rows(rng, rec, ang, 10.0, t, fc=1e9)
    write(f"{out}/ser_offgrid_t.csv", "record,angle_deg,spin_hz,t_s,output", rows)
    # Time running backwards in record 1 (two runs appended under one id).
    rows = []
    for rec, ang in enumerate(ANGLES[:4]):
        t = uniform(100.0, 30)
        if rec == 1:
            t = t[:15] + [x - 0.1 for x in t[15:]]
        rows += record_rows(rng, rec, ang, 10.0, t, fc=1e9)
    write(f"{out}/ser_time_backwards.csv", "record,angle_deg,spin_hz,t_s,output", rows)
    # 3 samples per spin cycle (30 Hz sampling, 10 Hz spin).
    rows = []
    for rec, ang in enumerate(ANGLES[:4]):
        rows += record_rows(rng, rec, ang, 10.0, uniform(30.0, 30), fc=1e9)
    write(f"{out}/ser_undersampled.csv", "record,angle_deg,spin_hz,t_s,output", rows)
    # A time column in ms under the name t_s, and one named t_ms with the output named adc.
    rows = []
    for rec, ang in enumerate(ANGLES):
        rows += record_rows(rng, rec, ang, 10.0, uniform(100.0, 60), fc=1e9)
    ms = []
    for r in rows:
        c = r.split(",")
        c[3] = f"{float(c[3]) * 1000:.3f}"
        ms.append(",".join(c))
    write(f"{out}/ser_t_in_ms.csv", "record,angle_deg,spin_hz,t_s,output", ms)
    write(f"{out}/ser_lab_t_ms.csv", "record,angle_deg,spin_hz,t_ms,adc", ms)
    # The same at one rate (4 Hz).
    write(f"{out}/ser_clipped_some.csv", "record,angle_deg,spin_hz,t_s,output",
          multi_rate(rng, [4], True, False, angles=list(range(0, 360, 30)), bias=180.0,
                     clip=(0, 255)))


if __name__ == "__main__":
    main()
