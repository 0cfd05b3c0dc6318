//! The engine against closed forms: noise-free estimates equal the truth, the
//! amplitude/average ratio under a first-order roll-off equals the filter's
//! discrete gain at the spin frequency, and with noise the (max − min)/2 ratio
//! exceeds the gain by the expected noise bias of the extremes, computed here
//! independently by quadrature of the distribution of the maximum.

use magsonde_mc::analysis::Quantity;
use magsonde_mc::engine::{EngineConfig, NoObserver, RunResult, run};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::summary::SummaryRow;
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;
use statrs::distribution::{ContinuousCDF, Normal};

/// Named tolerances.
mod tol {
    /// Noise-free estimates vs truth, relative (rounding of QR fits on ~10 points).
    pub const NOISE_FREE_REL: f64 = 1e-9;
    /// Noise-free ratio vs |H(f_spin)| (transient after the warm-up < 1e-20).
    pub const RATIO_GAIN_ABS: f64 = 1e-6;
    /// Noise bias: MC mean vs quadrature prediction, in MC standard errors.
    pub const NOISE_BIAS_SE: f64 = 4.0;
}

fn run_text(text: &str) -> RunResult {
    let sc = Scenario::parse("test.toml", text).expect("valid scenario");
    run(
        &sc.points().expect("points"),
        &EngineConfig::default(),
        &mut NoObserver,
    )
    .expect("run")
}

fn row<'a>(r: &'a RunResult, point: usize, est: &str, q: &str) -> &'a SummaryRow {
    r.points[point]
        .rows
        .iter()
        .find(|x| x.estimator == est && x.quantity.name() == q)
        .unwrap_or_else(|| panic!("no row {est}.{q}"))
}

const NOISE_FREE: &str = r#"
[sensor]
bias = 88.77
scale_factor_axial = 82.0
scale_factor_transverse = 69.5
mount_deg = 75.0
[experiment]
field = 0.46
angles_deg = [0.0, 30.0, 60.0, 120.0, 150.0, 180.0, 238.8]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
[monte_carlo]
trials = 7
[[analysis.estimator]]
name = "report"
[[analysis.estimator]]
name = "sine"
level = "sine3"
amplitude = "sine3"
[[analysis.estimator]]
name = "rms"
level = "mean"
amplitude = "rms"
[[analysis.estimator]]
name = "ortho"
sensor = "orthogonal"
"#;

#[test]
fn noise_free_estimates_equal_the_truth() {
    // 16 samples per cycle from roll phase 0 hit the crest and trough exactly,
    // so (max − min)/2 is exact too.
    let r = run_text(NOISE_FREE);
    let truths = [
        ("bias", 88.77),
        ("sf_average", 82.0),
        ("sf_amplitude", 69.5),
        ("ratio", 69.5 / 82.0),
    ];
    for est in ["report", "sine", "rms"] {
        for (q, t) in truths {
            let x = row(&r, 0, est, q);
            assert_eq!((x.n, x.n_failed), (7, 0), "{est}.{q}");
            assert_eq!(x.truth, Some(t));
            let m = x.mean.unwrap();
            assert!(
                ((m - t) / t).abs() < tol::NOISE_FREE_REL,
                "{est}.{q}: {m} vs {t}"
            );
            assert!(x.sd.unwrap() < tol::NOISE_FREE_REL * t.abs());
        }
    }
    // The orthogonal model on an inclined sensor: its "bias" is the mean
    // level over the angles, which differs from b; its amplitude scale factor
    // is Sf₂ sin θ₂ (Eq 3 ignores the mount angle).
    let o = row(&r, 0, "ortho", "sf_amplitude");
    let want = 69.5 * 75f64.to_radians().sin();
    assert!(((o.mean.unwrap() - want) / want).abs() < tol::NOISE_FREE_REL);
    assert!(
        r.points[0]
            .rows
            .iter()
            .all(|x| x.estimator != "ortho" || x.quantity != Quantity::Ratio)
    );
}

#[test]
fn rolloff_sweep_ratio_equals_the_filter_gain() {
    // sine3 and mean + √2·RMS over whole cycles are exact for a pure sinusoid
    // at the spin frequency; p2p is not (the samples miss the shifted crest).
    let text = r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
bandwidth = { model = "first_order", cutoff_hz = 16.0 }
[experiment]
field = 0.46
angles_deg = [0.0, 45.0, 90.0, 135.0, 180.0, 238.8]
spin_hz = 10.0
sample_rate_hz = 1000.0
cycles = 4
warmup_samples = 500
[monte_carlo]
trials = 2
[[analysis.estimator]]
name = "sine3"
level = "sine3"
amplitude = "sine3"
[[analysis.estimator]]
name = "rms"
amplitude = "rms"
[sweep]
[[sweep.param]]
path = "experiment.spin_hz"
values = [2.0, 5.0, 10.0, 20.0, 40.0]
"#;
    let r = run_text(text);
    assert_eq!(r.points.len(), 5);
    let mut gains = Vec::new();
    for (i, p) in r.points.iter().enumerate() {
        let g = p.filter.spin_gain;
        gains.push(g);
        for est in ["sine3", "rms"] {
            let ratio = row(&r, i, est, "ratio").mean.unwrap();
            assert!(
                (ratio - g).abs() < tol::RATIO_GAIN_ABS,
                "point {i} {est}: ratio {ratio} vs gain {g}"
            );
        }
    }
    // The gain falls with frequency (first-order low-pass at 16 Hz).
    assert!(gains.windows(2).all(|w| w[1] < w[0]));
    assert!((gains[2] - 0.848).abs() < 1e-3);
}

/// E[max_n (s_n + σ z_n)] for independent standard normal z_n, by quadrature of
/// E[X] = ∫₀^∞ (1 − F(x)) dx − ∫_{−∞}^0 F(x) dx with F(x) = Π Φ((x − s_n)/σ),
/// shifted to the largest s_n for accuracy.
fn expected_max(s: &[f64], sigma: f64) -> f64 {
    let z = Normal::new(0.0, 1.0).unwrap();
    let top = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let cdf = |x: f64| s.iter().map(|&v| z.cdf((x - v) / sigma)).product::<f64>();
    // Simpson on [top − 12σ, top + 12σ]; outside, F is 0 or 1 to < 1e-30.
    let (a, b, n) = (top - 12.0 * sigma, top + 12.0 * sigma, 4000);
    let h = (b - a) / n as f64;
    let mut acc = 0.0;
    for k in 0..=n {
        let x = a + k as f64 * h;
        let w = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        acc += w * (1.0 - cdf(x));
    }
    a + acc * h / 3.0
}

#[test]
fn with_noise_the_p2p_ratio_moves_by_the_noise_bias_of_the_extremes() {
    let sigma = 0.5;
    let text = format!(
        r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
bandwidth = {{ model = "first_order", cutoff_hz = 16.0 }}
noise = {{ sigma = {sigma} }}
[experiment]
field = 0.46
angles_deg = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
warmup_samples = 160
[monte_carlo]
trials = 4000
"#
    );
    let sc = Scenario::parse("test.toml", &text).unwrap();
    let r = run(
        &sc.points().unwrap(),
        &EngineConfig::default(),
        &mut NoObserver,
    )
    .unwrap();
    let gain = r.points[0].filter.spin_gain;
    let ratio = row(&r, 0, "report", "ratio");

    // Independent prediction: the noise-free filtered samples of each record,
    // E[(max − min)/2] by quadrature, then the OLS slope of these expected
    // amplitudes on |sin θm| (OLS is linear in y, so E[slope] = slope(E[y])).
    // Sf_avg is unbiased; its noise adds a second-order term (Var/mean² ≈ 3e-5)
    // far below the tolerance.
    let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone()).unwrap();
    let (mut xs, mut ys, mut y0) = (Vec::new(), Vec::new(), Vec::new());
    for &a in &sc.experiment.angles_deg {
        let rec = sim
            .simulate_record(a, &mut RecordKey::new(1, 0, 0, 0).rng())
            .unwrap();
        let neg: Vec<f64> = rec.filtered.iter().map(|v| -v).collect();
        let e_amp = 0.5 * (expected_max(&rec.filtered, sigma) + expected_max(&neg, sigma));
        xs.push(a.to_radians().sin().abs());
        ys.push(e_amp);
        let hi = rec
            .filtered
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let lo = rec.filtered.iter().copied().fold(f64::INFINITY, f64::min);
        y0.push(0.5 * (hi - lo));
    }
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let ratio_of = |y: &[f64]| {
        let my = y.iter().sum::<f64>() / n;
        let sxy: f64 = xs.iter().zip(y).map(|(x, y)| (x - mx) * (y - my)).sum();
        sxy / sxx / (0.46 * 75f64.to_radians().sin()) / 82.0
    };
    let predicted = ratio_of(&ys);
    // Without noise, p2p of the sampled, phase-shifted sinusoid misses the
    // crest: its ratio is below the gain.
    let noise_free = ratio_of(&y0);
    assert!(
        noise_free < gain,
        "noise-free p2p ratio {noise_free} vs gain {gain}"
    );
    let _ = my;

    let mean = ratio.mean.unwrap();
    let se = ratio.mc_se_mean.unwrap();
    // Sign, record by record: the noise bias of (max − min)/2 is positive,
    // and largest where the amplitude is small (at θm = 0° and 180° the
    // record is pure noise, E[range/2] ≈ 1.0σ for 32 samples). Regressed on
    // |sin θm| this raises the intercept and *lowers* the slope, so with the
    // report's design (records at 0° and 180°) the ratio falls below its
    // noise-free value.
    for (e, a0) in ys.iter().zip(&y0) {
        assert!(e > a0, "expected amplitude {e} vs noise-free {a0}");
    }
    println!(
        "gain {gain}, noise-free p2p ratio {noise_free}, predicted {predicted}, MC {mean} ± {se}"
    );
    assert!(
        predicted < noise_free && noise_free - mean > 10.0 * se,
        "mean {mean}, predicted {predicted}, noise-free {noise_free}, gain {gain}, se {se}"
    );
    // Size: the quadrature prediction within the Monte Carlo error.
    assert!(
        (mean - predicted).abs() < tol::NOISE_BIAS_SE * se,
        "mean {mean} vs predicted {predicted} (gain {gain}, se {se})"
    );
}
