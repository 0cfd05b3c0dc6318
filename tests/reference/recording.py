#!/usr/bin/env python3
"""Independent generator of a recorded multi-rate MAGSONDE experiment (numpy only).

It does not use magsonde. It writes the analog steady state of a single-axis sensor at
`--mount-deg` (default 75) to the spin axis on a body spinning at several rates, plus white
noise, 8-bit rounding and clipping, with the spin-table encoder angle as `roll_deg`:

    output(t) = b + Sf|M| cos θ2' cos θm + Sf|M| sin θ2' sin θm · G sin(θs(t) − φ)
    θs(t) = 2π f t + ψ (ψ random per record),   roll_deg = deg(θs(t) + encoder offset) mod 360

    --model rolloff:  θ2' = θ2, G = 1/√(1 + (f/fc)²), φ = atan(f/fc)   (first-order roll-off)
    --model mount:    θ2' = --true-mount-deg, G = 1, φ = 0              (mount error)
    --delay-ms τ:     the output lags by τ more: sin(θs(t) − φ − 2π f τ) (read-out delay)

The steady state of the first-order filter driven by the sinusoid is exact: the DC term
passes unchanged, the spin-frequency term is scaled by G and delayed by φ.

Outputs (under --out DIR):
    DIR/all.csv              record,angle_deg,spin_hz,t_s,output,roll_deg (magsonde's time series)
    DIR/lab/runs.csv         file,angle_deg,spin_hz (the run sheet)
    DIR/lab/rNNN.csv         '#' header lines, ';' delimiter, columns t_ms;adc;roll_deg

Example:
    python3 tests/reference/recording.py --model rolloff --fc 16 --seed 1 --out out/rec-rolloff
    python3 tests/reference/recording.py --model mount --true-mount-deg 72 --seed 1 --out out/rec-mount
"""
import argparse
import os

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", choices=["rolloff", "mount"], default="rolloff")
    ap.add_argument("--fc", type=float, default=16.0, help="cutoff of the roll-off (Hz)")
    ap.add_argument("--mount-deg", type=float, default=75.0, help="nominal mount angle")
    ap.add_argument("--true-mount-deg", type=float, default=72.0, help="true mount angle (mount model)")
    ap.add_argument("--rates", default="2,5,10,20", help="spin rates (Hz), comma-separated")
    ap.add_argument("--angles", default="0,30,60,90,120,150,180,210,240,270,300,330",
                    help="angles θm (degrees)")
    ap.add_argument("--fs", type=float, default=200.0, help="sample rate (Hz)")
    ap.add_argument("--cycles", type=int, default=3, help="spin cycles per record")
    ap.add_argument("--bias", type=float, default=128.0)
    ap.add_argument("--sf", type=float, default=180.0, help="scale factor (counts per field unit)")
    ap.add_argument("--field", type=float, default=0.46)
    ap.add_argument("--sigma", type=float, default=0.5, help="noise SD before rounding (counts)")
    ap.add_argument("--rate-jitter", type=float, default=0.002, help="relative spread of each record's rate")
    ap.add_argument("--encoder-offset-deg", type=float, default=7.0)
    ap.add_argument("--delay-ms", type=float, default=0.0,
                    help="read-out delay of the output behind the roll reference (ms)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    rng = np.random.default_rng(a.seed)
    rates = [float(x) for x in a.rates.split(",")]
    angles = [float(x) for x in a.angles.split(",")]
    th2 = np.radians(a.mount_deg if a.model == "rolloff" else a.true_mount_deg)
    os.makedirs(os.path.join(a.out, "lab"), exist_ok=True)
    rows = ["record,angle_deg,spin_hz,t_s,output,roll_deg"]
    sheet = ["file,angle_deg,spin_hz"]
    rec = 0
    for f0 in rates:
        for ang in angles:
            f = f0 * (1.0 + a.rate_jitter * rng.uniform(-1, 1))
            f = float(f"{f:.6f}")
            n = int(round(a.cycles * a.fs / f))
            t = np.arange(n) / a.fs
            psi = rng.uniform(0, 2 * np.pi)
            ths = 2 * np.pi * f * t + psi
            if a.model == "rolloff":
                g = 1.0 / np.sqrt(1.0 + (f / a.fc) ** 2)
                phi = np.arctan(f / a.fc)
            else:
                g, phi = 1.0, 0.0
            tm = np.radians(ang)
            y = (a.bias + a.sf * a.field * np.cos(th2) * np.cos(tm)
                 + a.sf * a.field * np.sin(th2) * np.sin(tm) * g
                 * np.sin(ths - phi - 2 * np.pi * f * a.delay_ms / 1000.0)
                 + a.sigma * rng.standard_normal(n))
            y = np.clip(np.round(y), 0, 255)
            roll = np.degrees(ths + np.radians(a.encoder_offset_deg)) % 360.0
            name = f"r{rec:03d}.csv"
            with open(os.path.join(a.out, "lab", name), "w") as fh:
                fh.write(f"# lab logger export, record {rec}\n# angle {ang} deg, spin {f} Hz\n")
                fh.write("t_ms;adc;roll_deg\n")
                for k in range(n):
                    fh.write(f"{1000 * t[k]:.6f};{int(y[k])};{roll[k]:.6f}\n")
            sheet.append(f"{name},{ang},{f}")
            for k in range(n):
                rows.append(f"{rec},{ang},{f},{t[k]:.9f},{int(y[k])},{roll[k]:.6f}")
            rec += 1
    with open(os.path.join(a.out, "all.csv"), "w") as fh:
        fh.write("\n".join(rows) + "\n")
    with open(os.path.join(a.out, "lab", "runs.csv"), "w") as fh:
        fh.write("\n".join(sheet) + "\n")


if __name__ == "__main__":
    main()
