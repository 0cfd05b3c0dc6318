//! Closed forms on synthetic sinusoids: whole-cycle mean and √2·RMS, peak-to-peak and midrange.

use crate::reduce_tol as tol;

use magsonde_est::reduce::{
    CycleWindow, Reduction, ReductionConfig, Series, ac_rms_amplitude, cycle_mean,
    half_peak_to_peak, midrange, reduce,
};
use std::f64::consts::TAU;

/// `C + A cos(2π f n/fs + φ)` for `n = 0..n`.
fn sinusoid(n: usize, fs: f64, f: f64, c: f64, a: f64, phi: f64) -> Vec<f64> {
    (0..n)
        .map(|k| c + a * (TAU * f * k as f64 / fs + phi).cos())
        .collect()
}

struct Case {
    n: usize,
    fs: f64,
    spin: f64,
    c: f64,
    a: f64,
    phi: f64,
}

/// Integer and non-integer samples per cycle, integer and fractional window lengths, records
/// that do and do not end on a cycle boundary, from 4.6 to 1234.5 samples per cycle.
const CASES: &[Case] = &[
    // P = 80 (integer), 5 whole cycles.
    Case {
        n: 400,
        fs: 1000.0,
        spin: 12.5,
        c: 84.0,
        a: 11.0,
        phi: 0.3,
    },
    // P = 80, record not a whole number of cycles (5.4 cycles).
    Case {
        n: 432,
        fs: 1000.0,
        spin: 12.5,
        c: 84.0,
        a: 11.0,
        phi: -1.2,
    },
    // P = 27.397…, L = 9P = 246.58 (fractional).
    Case {
        n: 250,
        fs: 200.0,
        spin: 7.3,
        c: 1.25,
        a: 0.8,
        phi: 0.4,
    },
    // P = 333.33…, N = 1000 = 3P exactly in exact arithmetic (snapping).
    Case {
        n: 1000,
        fs: 1000.0,
        spin: 3.0,
        c: -5.0,
        a: 2.0,
        phi: 2.0,
    },
    // P = 2.5 · 3.7… : P = 9.2592…, many cycles.
    Case {
        n: 4096,
        fs: 1000.0,
        spin: 108.0,
        c: 0.0,
        a: 1.0,
        phi: 0.0,
    },
    // P = 4.6 (few samples per cycle).
    Case {
        n: 97,
        fs: 46.0,
        spin: 10.0,
        c: 3.0,
        a: 7.0,
        phi: 1.0,
    },
    // P = 1234.5, just over one cycle.
    Case {
        n: 1300,
        fs: 2469.0,
        spin: 2.0,
        c: 125.0,
        a: 10.0,
        phi: -2.5,
    },
    // P = 17.3 with one cycle only.
    Case {
        n: 18,
        fs: 173.0,
        spin: 10.0,
        c: 1.0,
        a: 1.0,
        phi: 0.7,
    },
];

/// Mean over whole cycles of `C + A cos(ωn + φ)` is exactly `C` (closed form: the integral of a
/// cosine over whole periods vanishes), including non-integer samples per cycle.
#[test]
fn whole_cycle_mean_is_exact() {
    for (i, c) in CASES.iter().enumerate() {
        let y = sinusoid(c.n, c.fs, c.spin, c.c, c.a, c.phi);
        let s = Series::new(&y, c.fs).unwrap();
        let m = cycle_mean(&s, c.spin).unwrap();
        let scale = c.c.abs() + c.a;
        assert!(
            (m - c.c).abs() <= tol::CLOSED_FORM * scale,
            "case {i}: mean {m} vs {}",
            c.c
        );
        // Through the `reduce` front end too.
        let r = reduce(&s, Reduction::Mean, &ReductionConfig::new(c.spin)).unwrap();
        assert_eq!(r.level.unwrap().value, m, "case {i}");
    }
}

/// `√2·RMS` of the AC part over whole cycles is exactly `A` (closed form: mean of `cos²` over
/// whole periods is 1/2).
#[test]
fn whole_cycle_rms_amplitude_is_exact() {
    for (i, c) in CASES.iter().enumerate() {
        let y = sinusoid(c.n, c.fs, c.spin, c.c, c.a, c.phi);
        let s = Series::new(&y, c.fs).unwrap();
        let a = ac_rms_amplitude(&s, c.spin).unwrap();
        let scale = c.c.abs() + c.a;
        assert!(
            (a - c.a).abs() <= tol::CLOSED_FORM * scale,
            "case {i}: rms amplitude {a} vs {}",
            c.a
        );
    }
}

/// Integer samples per cycle: the window is the plain average of the first `K·P` samples, as in
/// ARL-MR-524 ("the sum of the magnetometer output over a spin cycle").
#[test]
fn integer_samples_per_cycle_is_plain_average() {
    // fs = 1000, spin = 12.5 → P = 80; N = 432 → K = 5, 400 samples.
    let y: Vec<f64> = (0..432)
        .map(|n| ((n * 37) % 101) as f64 * 0.25 - 3.0)
        .collect();
    let s = Series::new(&y, 1000.0).unwrap();
    let w = CycleWindow::new(y.len(), 1000.0, 12.5).unwrap();
    assert_eq!(w.cycles(), 5);
    assert_eq!(w.fractional_weight(), 0.0);
    assert_eq!(w.end(), 400);
    let plain = y[..400].iter().sum::<f64>() / 400.0;
    let m = cycle_mean(&s, 12.5).unwrap();
    assert!(
        (m - plain).abs() <= tol::CLOSED_FORM * 25.0,
        "{m} vs {plain}"
    );
    assert_eq!(w.sum_weights(), 400.0);
    assert_eq!(w.sum_sq_weights(), 400.0);
    for n in 0..432 {
        assert_eq!(w.weight(n), if n < 400 { 1.0 } else { 0.0 }, "weight {n}");
    }
}

/// Fractional windows: weights sum to about `L = K·P`, the base weight of the last window
/// sample is `L − ⌊L⌋`, and the variance inflation stays small for ≥ 4.6 samples per cycle.
#[test]
fn fractional_window_structure() {
    for (i, c) in CASES.iter().enumerate() {
        let w = CycleWindow::new(c.n, c.fs, c.spin).unwrap();
        let p = c.fs / c.spin;
        assert_eq!(
            w.cycles(),
            ((c.n as f64 / p) + 1e-9).floor() as usize,
            "case {i}"
        );
        assert!(
            (w.length() - w.cycles() as f64 * p).abs() < 1e-9 * p,
            "case {i}"
        );
        assert!(
            (w.sum_weights() - w.length()).abs() < 1.0,
            "case {i}: Σw {}",
            w.sum_weights()
        );
        let inflation = w.length() / w.effective_samples();
        assert!(
            inflation > 0.8 && inflation <= 1.25,
            "case {i}: inflation {inflation}"
        );
        assert_eq!(w.harmonics(), 2, "case {i}");
        assert!(w.end() <= c.n, "case {i}");
        let total: f64 = (0..c.n).map(|n| w.weight(n)).sum();
        assert!(
            (total - w.sum_weights()).abs() < 1e-9 * w.length(),
            "case {i}"
        );
        let total2: f64 = (0..c.n).map(|n| w.weight(n).powi(2)).sum();
        assert!(
            (total2 - w.sum_sq_weights()).abs() < 1e-9 * w.length(),
            "case {i}"
        );
    }
}

/// Without the end correction the zero-order-hold mean of a sinusoid is *not* exact for
/// fractional windows — so the exactness test above can fail. Closed form of the plain
/// fractional-end rule `(Σ_{n<M} yₙ + φ y_M)/L` for `y = cos(ωn)`:
/// `Re[(1 − e^{iωM})/(1 − e^{iω}) + φ e^{iωM}] / L`.
#[test]
fn uncorrected_fractional_rule_has_the_predicted_error() {
    let (n, fs, spin) = (250usize, 200.0, 7.3);
    let w = CycleWindow::new(n, fs, spin).unwrap();
    let omega = TAU * spin / fs;
    let l = w.length();
    let m = l.floor() as usize;
    let frac = w.fractional_weight();
    assert!(frac > 0.1);
    let y: Vec<f64> = (0..n).map(|k| (omega * k as f64).cos()).collect();
    let zoh = (y[..m].iter().sum::<f64>() + frac * y[m]) / l;
    // Closed form via complex arithmetic.
    let (num_r, num_i) = (1.0 - (omega * m as f64).cos(), -(omega * m as f64).sin());
    let (den_r, den_i) = (1.0 - omega.cos(), -omega.sin());
    let den = den_r * den_r + den_i * den_i;
    let re = (num_r * den_r + num_i * den_i) / den + frac * (omega * m as f64).cos();
    let predicted = re / l;
    assert!((zoh - predicted).abs() < 1e-12, "{zoh} vs {predicted}");
    assert!(
        predicted.abs() > 1e-6,
        "the uncorrected rule should be visibly off: {predicted}"
    );
    let s = Series::new(&y, fs).unwrap();
    assert!(cycle_mean(&s, spin).unwrap().abs() < tol::CLOSED_FORM);
}

/// `(max − min)/2` of a sinusoid sampled at its crests and troughs is exactly `A`; the
/// midrange is exactly `C`.
#[test]
fn peak_to_peak_at_the_peaks() {
    // f = fs/2k puts samples at phase multiples of π/k, including 0 and π when φ = 0.
    let cases: &[(usize, f64, f64, f64, f64)] = &[
        (64, 1000.0, 62.5, 83.5, 11.0),
        (40, 100.0, 12.5, 0.0, 3.5),
        (12, 6.0, 1.0, -2.0, 0.25),
    ];
    for &(n, fs, f, c, a) in cases {
        let y = sinusoid(n, fs, f, c, a, 0.0);
        let s = Series::new(&y, fs).unwrap();
        let scale = c.abs() + a;
        assert!(
            (half_peak_to_peak(&s) - a).abs() <= tol::CLOSED_FORM * scale,
            "p2p n={n}"
        );
        assert!(
            (midrange(&s) - c).abs() <= tol::CLOSED_FORM * scale,
            "midrange n={n}"
        );
        let cfg = ReductionConfig::new(f);
        let r = reduce(&s, Reduction::PeakToPeak, &cfg).unwrap();
        let v = r.amplitude.unwrap();
        assert_eq!(v.std_error, None);
        assert!((v.value - a).abs() <= tol::CLOSED_FORM * scale);
        assert!(r.level.is_none() && r.sine.is_none());
    }
}

/// Off the peaks, `(max − min)/2 = A cos(π/(2P))`-type undershoot: for samples at phases
/// `π/P·(2k+1)` (half a sample away from the crest) the extremes are `A cos(π/P)`.
#[test]
fn peak_to_peak_between_samples_undershoots() {
    let (fs, f, a) = (1000.0, 62.5, 2.0); // P = 16
    let p = fs / f;
    let phi = std::f64::consts::PI / p; // crest midway between two samples
    let y = sinusoid(64, fs, f, 0.0, a, phi);
    let s = Series::new(&y, fs).unwrap();
    let expected = a * (std::f64::consts::PI / p).cos();
    assert!((half_peak_to_peak(&s) - expected).abs() <= tol::CLOSED_FORM * a);
}

/// Below ≈ 4.5 samples per cycle the second-harmonic constraint would blow up the weights; the
/// window then annihilates the fundamental only: the mean stays exact, the variance factor
/// bounded.
#[test]
fn few_samples_per_cycle_keep_the_mean_exact() {
    // (n, fs, spin): P = 2.1, 3.0001, 3.7.
    for (n, fs, spin) in [(10usize, 21.0, 10.0), (7, 30.001, 10.0), (40, 37.0, 10.0)] {
        let w = CycleWindow::new(n, fs, spin).unwrap();
        assert!(w.harmonics() >= 1, "P = {}", fs / spin);
        let inflation = w.length() / w.effective_samples();
        assert!(
            inflation <= 1.25,
            "P = {}: inflation {inflation}",
            fs / spin
        );
        let y = sinusoid(n, fs, spin, 5.0, 2.0, 0.4);
        let s = Series::new(&y, fs).unwrap();
        let m = cycle_mean(&s, spin).unwrap();
        assert!(
            (m - 5.0).abs() <= tol::CLOSED_FORM * 7.0,
            "P = {}: mean {m}",
            fs / spin
        );
    }
}
