//! The noise-free value of each (point, estimator, quantity): the estimator on
//! the same chain with every random draw off. Under a first-order roll-off it
//! is the attenuated amplitude |H(f)|·Sf₂ (closed form, est::response), not the
//! sensor's parameter; the intervals cover it at about the nominal rate while
//! they almost never cover the truth; it does not depend on the seed.

use magsonde_est::response::first_order_gain_at;
use magsonde_mc::engine::{EngineConfig, NoObserver, RunResult, run};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::summary::SummaryRow;

/// Named tolerances.
mod tol {
    /// sine3 on a noise-free record vs |H|·Sf₂ of the discrete filter,
    /// relative (rounding of the fits; the transient after the warm-up is
    /// below 1e-20).
    pub const SINE3_REL: f64 = 1e-9;
    /// The discrete filter's |H| vs the analog first-order gain of
    /// est::response at fs = 1000 Hz, fc = 10 Hz (bilinear warping and the
    /// discretization: relative ~1e-3 at f/fs = 0.01).
    pub const ANALOG_REL: f64 = 2e-3;
    /// (max − min)/2 vs |H|·Sf₂: the samples miss the crest by at most half
    /// a sample period, 1 − cos(π f/fs) ≈ 5e-4 at f/fs = 0.01.
    pub const P2P_REL: f64 = 5e-4;
    /// Coverage vs its nominal 95 %, in binomial standard errors.
    pub const COVERAGE_SE: f64 = 4.0;
    /// Coverage of the truth under a −3 dB roll-off: essentially never.
    pub const COVERAGE_TRUTH_MAX: f64 = 0.01;
}

/// No record at θm = 0° or 180°: there the amplitude is zero and |A| of a
/// noisy record is Rayleigh-biased, which no straight-line interval covers.
const ROLLOFF: &str = r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
bandwidth = { model = "first_order", cutoff_hz = 10.0 }
noise = { sigma = 0.5 }
[experiment]
field = 0.46
angles_deg = [20.0, 45.0, 70.0, 90.0, 110.0, 135.0, 160.0]
spin_hz = 10.0
sample_rate_hz = 1000.0
cycles = 4
roll_phase_deg = "random"
warmup_samples = 2000
[monte_carlo]
trials = TRIALS
seed = SEED
[[analysis.estimator]]
name = "report"
[[analysis.estimator]]
name = "sine"
level = "sine3"
amplitude = "sine3"
"#;

fn run_with(trials: u64, seed: u64) -> RunResult {
    let text = ROLLOFF
        .replace("TRIALS", &trials.to_string())
        .replace("SEED", &seed.to_string());
    let sc = Scenario::parse("test.toml", &text).expect("valid scenario");
    run(
        &sc.points().expect("points"),
        &EngineConfig::default(),
        &mut NoObserver,
    )
    .expect("run")
}

fn row<'a>(r: &'a RunResult, est: &str, q: &str) -> &'a SummaryRow {
    r.points[0]
        .rows
        .iter()
        .find(|x| x.estimator == est && x.quantity.name() == q)
        .unwrap_or_else(|| panic!("no row {est}.{q}"))
}

#[test]
fn noise_free_amplitude_is_the_attenuated_one() {
    let r = run_with(3, 1);
    let gain = r.points[0].filter.spin_gain;
    let analog = first_order_gain_at(10.0, 10.0);
    assert!(
        ((gain - analog) / analog).abs() < tol::ANALOG_REL,
        "{gain} vs {analog}"
    );
    let want = gain * 82.0;
    let sine = row(&r, "sine", "sf_amplitude");
    assert_eq!(sine.truth, Some(82.0));
    let nf = sine.noise_free.expect("noise-free sine3 amplitude");
    assert!(
        ((nf - want) / want).abs() < tol::SINE3_REL,
        "{nf} vs {want}"
    );
    let p2p = row(&r, "report", "sf_amplitude").noise_free.expect("p2p");
    assert!(p2p <= want * (1.0 + 1e-12) && ((p2p - want) / want).abs() < tol::P2P_REL);
    // The average line passes the DC level unattenuated: its noise-free value
    // is the sensor's parameter, and the ratio's is the gain.
    let avg = row(&r, "sine", "sf_average").noise_free.expect("average");
    assert!(((avg - 82.0) / 82.0).abs() < tol::SINE3_REL);
    let ratio = row(&r, "sine", "ratio").noise_free.expect("ratio");
    assert!(((ratio - gain) / gain).abs() < tol::SINE3_REL);
    // bias_vs_noise_free is mean − noise_free, bias is mean − truth.
    let m = sine.mean.expect("mean");
    assert_eq!(sine.bias_vs_noise_free, Some(m - nf));
    assert_eq!(sine.bias, Some(m - 82.0));
}

#[test]
fn noise_free_value_does_not_depend_on_the_seed() {
    let (a, b) = (run_with(2, 1), run_with(2, 99));
    for (x, y) in a.points[0].rows.iter().zip(&b.points[0].rows) {
        assert!(x.noise_free.is_some(), "{}.{}", x.estimator, x.quantity);
        assert_eq!(
            x.noise_free.map(f64::to_bits),
            y.noise_free.map(f64::to_bits),
            "{}.{}",
            x.estimator,
            x.quantity
        );
        // With noise the estimates do depend on the seed.
        assert_ne!(x.mean, y.mean);
    }
}

#[test]
fn coverage_of_the_noise_free_value_is_nominal_under_rolloff() {
    let r = run_with(400, 7);
    let s = row(&r, "sine", "sf_amplitude");
    let n = s.coverage_n as f64;
    assert!(n >= 390.0);
    let cov_truth = s.coverage.expect("coverage");
    assert!(
        cov_truth <= tol::COVERAGE_TRUTH_MAX,
        "vs truth: {cov_truth}"
    );
    let cov = s.coverage_vs_noise_free.expect("coverage vs noise-free");
    let se = (0.95 * 0.05 / n).sqrt();
    assert!(
        (cov - 0.95).abs() < tol::COVERAGE_SE * se,
        "vs noise-free: {cov} (n = {n})"
    );
}

/// With a random roll phase the noise-free value is the mean over phases:
/// with n = 8 samples per cycle locked to the spin (no filter, no ADC), the
/// (max − min)/2 amplitude of A·cos(φ + 2πj/n) is A·cos(δ), δ ∈ [−π/n, π/n]
/// the distance of φ to the nearest sample, so its mean over a uniform φ is
/// A·(n/π)·sin(π/n) = 0.97450·A. At the single phase φ₀ = 0 it would be A.
#[test]
fn random_phase_noise_free_p2p_is_the_phase_mean() {
    const LOCKED: &str = r#"
[sensor]
bias = 100.0
scale_factor = 50.0
mount_deg = 75.0
noise = { sigma = 0.5 }
[experiment]
field = 1.0
angles_deg = [30.0, 60.0, 90.0, 120.0, 150.0]
spin_hz = 10.0
sample_rate_hz = 80.0
cycles = 4
roll_phase_deg = "random"
[monte_carlo]
trials = 2
seed = 1
[[analysis.estimator]]
name = "report"
"#;
    /// The midpoint rule over 64 phases (8 per period of the amplitude in φ)
    /// vs the exact mean of cos(δ): below 1e-3 relative.
    const PHASE_MEAN_REL: f64 = 1e-3;
    let sc = Scenario::parse("locked.toml", LOCKED).expect("valid scenario");
    let r = run(
        &sc.points().expect("points"),
        &EngineConfig::default(),
        &mut NoObserver,
    )
    .expect("run");
    let n = 8.0_f64;
    let want = 50.0 * (n / std::f64::consts::PI) * (std::f64::consts::PI / n).sin();
    let nf = row(&r, "report", "sf_amplitude")
        .noise_free
        .expect("noise-free p2p");
    assert!(
        ((nf - want) / want).abs() < PHASE_MEAN_REL,
        "noise-free p2p scale factor {nf} vs the phase mean {want} (φ₀ = 0 would give 50)"
    );
    // The level is phase-free: the mean of whole cycles.
    let avg = row(&r, "report", "sf_average").noise_free.expect("average");
    assert!((avg - 50.0).abs() < 1e-9, "{avg}");
}
