//! Property tests: shift/scale equivariance of the reductions and least-squares orthogonality.

use crate::reduce_tol as tol;

use magsonde_est::reduce::{Quantity, Reduction, ReductionConfig, Series, reduce, sine_fit_3};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// A noisy sinusoidal record: `c + a cos(2π f n/fs + φ) + noise`, 2–12 cycles, 8–60 samples
/// per cycle (non-integer), bounded pseudo-noise from proptest.
fn record() -> impl Strategy<Value = (Vec<f64>, f64, f64)> {
    (
        8.0f64..60.0,
        2.0f64..12.0,
        -100.0f64..100.0,
        0.5f64..20.0,
        -3.1f64..3.1,
        0.0f64..0.2,
    )
        .prop_flat_map(|(p, cycles, c, a, phi, sigma)| {
            let n = (p * cycles).ceil() as usize + 1;
            (
                Just((p, c, a, phi, sigma, n)),
                proptest::collection::vec(-1.0f64..1.0, n),
            )
        })
        .prop_map(|((p, c, a, phi, sigma, n), noise)| {
            let fs = 100.0;
            let spin = fs / p;
            let y = (0..n)
                .map(|k| c + a * (TAU * spin * k as f64 / fs + phi).cos() + sigma * a * noise[k])
                .collect();
            (y, fs, spin)
        })
}

fn all(y: &[f64], fs: f64, spin: f64) -> Vec<(Reduction, Quantity, f64, Option<f64>)> {
    let s = Series::new(y, fs).unwrap();
    let cfg = ReductionConfig::new(spin);
    let mut out = Vec::new();
    for red in Reduction::ALL {
        let r = reduce(&s, red, &cfg).unwrap();
        for q in [Quantity::Level, Quantity::Amplitude] {
            if let Some(v) = r.get(q) {
                out.push((red, q, v.value, v.std_error));
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// `y + s`: levels shift by `s`, amplitudes and standard errors are unchanged.
    #[test]
    fn shift_moves_levels_only((y, fs, spin) in record(), shift in -1000.0f64..1000.0) {
        let shifted: Vec<f64> = y.iter().map(|v| v + shift).collect();
        let base = all(&y, fs, spin);
        let moved = all(&shifted, fs, spin);
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs())) + shift.abs();
        for ((red, q, v0, e0), (_, _, v1, e1)) in base.iter().zip(&moved) {
            let want = if *q == Quantity::Level { v0 + shift } else { *v0 };
            prop_assert!((v1 - want).abs() <= tol::INVARIANCE * scale, "{red} {q:?}: {v1} vs {want}");
            match (e0, e1) {
                (Some(a), Some(b)) => prop_assert!((a - b).abs() <= tol::INVARIANCE * scale, "{red} se {a} vs {b}"),
                (None, None) => {}
                _ => prop_assert!(false, "{red}: std_error presence changed"),
            }
        }
    }

    /// `k·y`: every value and standard error scales by `|k|` (levels by `k`).
    #[test]
    fn scale_scales_everything((y, fs, spin) in record(), k in prop_oneof![-50.0f64..-0.02, 0.02f64..50.0]) {
        let scaled: Vec<f64> = y.iter().map(|v| v * k).collect();
        let base = all(&y, fs, spin);
        let sc = all(&scaled, fs, spin);
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for ((red, q, v0, e0), (_, _, v1, e1)) in base.iter().zip(&sc) {
            let want = if *q == Quantity::Level { v0 * k } else { v0 * k.abs() };
            prop_assert!((v1 - want).abs() <= tol::INVARIANCE * scale * k.abs(), "{red} {q:?}: {v1} vs {want}");
            if let (Some(a), Some(b)) = (e0, e1) {
                prop_assert!((b - a * k.abs()).abs() <= tol::INVARIANCE * scale * k.abs(), "{red} se");
            }
        }
    }

    /// Three-parameter fit residuals are orthogonal to `cos ωt`, `sin ωt` and `1`, and their sum
    /// of squares is the reported SSR.
    #[test]
    fn sine3_residuals_are_orthogonal((y, fs, spin) in record(), detune in 0.9f64..1.1, t0 in -2.0f64..2.0) {
        let s = Series::with_t0(&y, fs, t0).unwrap();
        let f = spin * detune;
        let fit = sine_fit_3(&s, f).unwrap();
        let r = fit.residuals(&s);
        let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        let regressors: [Box<dyn Fn(f64) -> f64>; 3] = [
            Box::new(|t: f64| (TAU * f * t).cos()),
            Box::new(|t: f64| (TAU * f * t).sin()),
            Box::new(|_| 1.0),
        ];
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (j, x) in regressors.iter().enumerate() {
            let xs: Vec<f64> = (0..y.len()).map(|n| x(s.time(n))).collect();
            let xn = xs.iter().map(|v| v * v).sum::<f64>().sqrt();
            let dot: f64 = r.iter().zip(&xs).map(|(a, b)| a * b).sum();
            // Relative to ‖r‖‖x‖, with an absolute floor for near-perfect fits.
            let bound = tol::ORTHOGONALITY * xn * (rn + 1e-3 * scale);
            prop_assert!(dot.abs() <= bound, "regressor {j}: {dot:e} > {bound:e}");
        }
        prop_assert!((rn * rn - fit.ssr).abs() <= 1e-9 * (fit.ssr + 1e-6 * scale * scale));
    }
}
