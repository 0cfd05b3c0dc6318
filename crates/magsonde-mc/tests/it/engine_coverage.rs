//! Coverage of the OLS intervals: with Gaussian noise and no quantization the
//! record means are Gaussian with one variance, so the average line satisfies
//! the OLS assumptions exactly and its 95 % t intervals (bias = intercept,
//! Sf_avg = slope/(|M| cos θ₂)) must cover the truth 95 % of the time.

use magsonde_mc::engine::{EngineConfig, NoObserver, run};
use magsonde_mc::scenario::Scenario;

/// |coverage − 0.95| allowed: 1 % (the binomial se at 20 000 trials is 0.15 %,
/// so this is a > 6 se band).
const COVERAGE_TOL: f64 = 0.01;

#[test]
fn ols_slope_and_intercept_intervals_cover_95_percent() {
    // 2 cycles × 16 samples per record keeps 20 000 trials at a few seconds
    // in the test profile.
    let text = r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
noise = { sigma = 0.5 }
[experiment]
field = 0.46
angles_deg = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
roll_phase_deg = "random"
[monte_carlo]
trials = 20000
seed = 7
"#;
    let sc = Scenario::parse("coverage.toml", text).unwrap();
    let r = run(
        &sc.points().unwrap(),
        &EngineConfig::default(),
        &mut NoObserver,
    )
    .unwrap();
    for q in ["sf_average", "bias"] {
        let row = r.points[0]
            .rows
            .iter()
            .find(|x| x.quantity.name() == q)
            .unwrap();
        assert_eq!((row.n, row.n_failed, row.coverage_n), (20000, 0, 20000));
        let c = row.coverage.unwrap();
        println!("{q}: coverage {c} ± {}", row.coverage_se.unwrap());
        assert!((c - 0.95).abs() < COVERAGE_TOL, "{q}: coverage {c}");
    }
}
