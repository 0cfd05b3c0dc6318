//! Reductions of noisy records on seeded draws: the peak-to-peak noise bias and the
//! white-noise standard errors of the whole-cycle mean and RMS amplitude.

use crate::reduce_tol as tol;

use magsonde_est::reduce::{CycleWindow, Reduction, ReductionConfig, Series, reduce};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::TAU;

fn sinusoid(n: usize, fs: f64, f: f64, c: f64, a: f64, phi: f64) -> Vec<f64> {
    (0..n)
        .map(|k| c + a * (TAU * f * k as f64 / fs + phi).cos())
        .collect()
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt(),
    )
}

/// For a sine plus Gaussian noise, `E[(max − min)/2] > A`: the extremes collect the largest
/// noise excursions. Checked on seeded data with the mean bias more than 5 standard errors of
/// the Monte Carlo mean above zero, for several noise levels and sampling densities (the size
/// of the bias is quantified elsewhere).
#[test]
fn peak_to_peak_is_biased_upwards_by_noise() {
    // (fs, spin, n, A, σ): crest sampled (P = 80 and integer), off-crest (P = 27.4), coarse.
    let cases = [
        (1000.0, 12.5, 400, 11.0, 0.5),
        (200.0, 7.3, 250, 0.8, 0.05),
        (100.0, 9.7, 60, 3.0, 0.3),
    ];
    for (i, &(fs, spin, n, a, sigma)) in cases.iter().enumerate() {
        let clean = sinusoid(n, fs, spin, 84.0, a, 0.0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7 + i as u64);
        let noise = Normal::new(0.0, sigma).unwrap();
        let cfg = ReductionConfig::new(spin);
        let bias: Vec<f64> = (0..400)
            .map(|_| {
                let y: Vec<f64> = clean.iter().map(|v| v + noise.sample(&mut rng)).collect();
                let s = Series::new(&y, fs).unwrap();
                reduce(&s, Reduction::PeakToPeak, &cfg)
                    .unwrap()
                    .amplitude
                    .unwrap()
                    .value
                    - a
            })
            .collect();
        let (m, sd) = mean_sd(&bias);
        let se = sd / (bias.len() as f64).sqrt();
        assert!(m > 5.0 * se, "case {i}: mean bias {m:.4e} ± {se:.1e}");
    }
}

/// Reported standard errors of the whole-cycle mean and RMS amplitude agree with the spread
/// over seeded draws (integer and non-integer samples per cycle).
#[test]
fn mean_and_rms_standard_errors_match_the_spread() {
    for (i, &(fs, spin, n, sigma)) in [(1000.0, 12.5, 432usize, 0.3), (200.0, 7.3, 250, 0.1)]
        .iter()
        .enumerate()
    {
        let (c, a) = (84.0, 2.0);
        let clean = sinusoid(n, fs, spin, c, a, 0.3);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(99 + i as u64);
        let noise = Normal::new(0.0, sigma).unwrap();
        let cfg = ReductionConfig::new(spin);
        let (mut means, mut amps, mut se_m, mut se_a) = (Vec::new(), Vec::new(), 0.0, 0.0);
        for _ in 0..tol::SE_DRAWS {
            let y: Vec<f64> = clean.iter().map(|v| v + noise.sample(&mut rng)).collect();
            let s = Series::new(&y, fs).unwrap();
            let m = reduce(&s, Reduction::Mean, &cfg).unwrap().level.unwrap();
            let r = reduce(&s, Reduction::Rms, &cfg).unwrap().amplitude.unwrap();
            means.push(m.value);
            amps.push(r.value);
            se_m += m.std_error.unwrap();
            se_a += r.std_error.unwrap();
        }
        let k = tol::SE_DRAWS as f64;
        let (mm, sd_m) = mean_sd(&means);
        let (ma, sd_a) = mean_sd(&amps);
        assert!(
            ((se_m / k) / sd_m - 1.0).abs() <= tol::SE_SPREAD_REL,
            "case {i}: mean SE {} vs SD {sd_m}",
            se_m / k
        );
        assert!(
            ((se_a / k) / sd_a - 1.0).abs() <= tol::SE_SPREAD_REL,
            "case {i}: rms SE {} vs SD {sd_a}",
            se_a / k
        );
        // The mean is unbiased; the RMS amplitude carries the documented noise bias
        // E[â²] ≈ A² + 2σ² (so E[â] ≈ A + σ²/A), well inside a few SE here.
        assert!(
            (mm - c).abs() < 5.0 * sd_m / k.sqrt(),
            "case {i}: mean {mm}"
        );
        let expected = (a * a + 2.0 * sigma * sigma).sqrt();
        assert!(
            (ma - expected).abs() < 5.0 * sd_a / k.sqrt() + 1e-3 * a,
            "case {i}: rms {ma} vs {expected}"
        );
        // The white-noise SE of the mean is σ/√(effective samples) of the window.
        let w = CycleWindow::new(n, fs, spin).unwrap();
        let theory = sigma / w.effective_samples().sqrt();
        assert!(
            ((se_m / k) / theory - 1.0).abs() < 0.03,
            "case {i}: {} vs {theory}",
            se_m / k
        );
    }
}

/// `std_errors = false` skips the extra pass and leaves the standard errors empty.
#[test]
fn std_errors_can_be_switched_off() {
    let y = sinusoid(250, 200.0, 7.3, 1.0, 1.0, 0.0);
    let s = Series::new(&y, 200.0).unwrap();
    let mut cfg = ReductionConfig::new(7.3);
    cfg.std_errors = false;
    for red in [Reduction::Mean, Reduction::Rms] {
        let r = reduce(&s, red, &cfg).unwrap();
        let v = r.level.or(r.amplitude).unwrap();
        assert_eq!(v.std_error, None, "{red}");
    }
}
