//! The candidate-explanation scenarios of the discrepancy study
//! (`scenarios/discrepancy/*.toml`): every file parses, every sweep point
//! validates, a tiny run of each succeeds without failed trials, and the
//! noise-free variants show the signature of their hypothesis, each against
//! an independent closed form computed here:
//!
//! - roll-off: the sine3 ratio equals the discrete filter gain |H(f_spin)|
//!   and falls with f_spin;
//! - mount error: ratio = tan θ₂′/tan θ₂, the same at every spin rate;
//! - Eq 5: ratio = Sf₂/Sf₁;
//! - spin-axis offset δ: the estimates are the OLS of the true regressors
//!   cos(θm + δ), |sin(θm + δ)| on the nominal ones cos θm, |sin θm|;
//! - non-integer averaging window: `mean_all` differs from the whole-cycle
//!   mean except at whole cycles, the whole-cycle mean is exact everywhere.

use std::path::PathBuf;

use magsonde_mc::engine::{EngineConfig, NoObserver, RunResult, run};
use magsonde_mc::scenario::{ANGLE_SETS, Scenario};
use magsonde_mc::summary::SummaryRow;

/// Named tolerances.
mod tol {
    /// Noise-free estimates vs a closed form, relative (QR fits on 12 points).
    pub const NOISE_FREE_REL: f64 = 1e-9;
    /// Noise-free sine3 ratio vs |H(f_spin)| or tan θ₂′/tan θ₂, absolute
    /// (filter transient after the warm-up < 1e-10).
    pub const RATIO_ABS: f64 = 1e-6;
    /// A plain mean over a non-integer window must move Sf_avg by more than
    /// this (relative); the leakage at 1.5 cycles is several per cent.
    pub const LEAKAGE_MIN_REL: f64 = 1e-2;
}

/// Every file the study needs.
const EXPECTED: &[&str] = &[
    "a-rolloff-first-order",
    "a-rolloff-second-order",
    "b-mount-error",
    "c-sampling",
    "d-quantization",
    "e-noise-bias",
    "f-noninteger-cycles",
    "g-spin-axis-alignment",
    "h-eq5-scale-factors",
    "frequency-rolloff",
    "frequency-mount",
    "frequency-sampling",
];

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/discrepancy")
}

/// (file stem, text) of every scenario in the folder, sorted.
fn files() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = std::fs::read_dir(dir())
        .expect("scenarios/discrepancy exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
            let text = std::fs::read_to_string(&p).expect("readable");
            (stem, text)
        })
        .collect();
    out.sort();
    out
}

fn text_of(stem: &str) -> String {
    std::fs::read_to_string(dir().join(format!("{stem}.toml"))).expect("scenario file")
}

fn run_scenario(sc: &Scenario) -> RunResult {
    run(
        &sc.points().expect("points"),
        &EngineConfig::default(),
        &mut NoObserver,
    )
    .expect("run")
}

/// The noise-free variant of a scenario file: no noise, no ADC, roll phase 0
/// (with 32 samples per cycle the samples then hit the crests, so
/// (max − min)/2 is exact), 2 trials. The sweep is kept.
fn noise_free(stem: &str) -> Scenario {
    let mut doc: toml::Table = toml::from_str(&text_of(stem)).expect("toml");
    let sensor = doc["sensor"].as_table_mut().unwrap();
    sensor.remove("noise");
    sensor.remove("adc");
    let exp = doc["experiment"].as_table_mut().unwrap();
    exp.insert("roll_phase_deg".into(), toml::Value::Float(0.0));
    let mc = doc["monte_carlo"].as_table_mut().unwrap();
    mc.insert("trials".into(), toml::Value::Integer(2));
    let text = toml::to_string(&doc).expect("serialize");
    Scenario::parse(&format!("{stem}-noise-free.toml"), &text).expect("noise-free variant")
}

fn row<'a>(r: &'a RunResult, point: usize, est: &str, q: &str) -> &'a SummaryRow {
    r.points[point]
        .rows
        .iter()
        .find(|x| x.estimator == est && x.quantity.name() == q)
        .unwrap_or_else(|| panic!("no row {est}.{q} at point {point}"))
}

fn mean(r: &RunResult, point: usize, est: &str, q: &str) -> f64 {
    let x = row(r, point, est, q);
    assert_eq!(x.n_failed, 0, "{est}.{q} at point {point}");
    x.mean.expect("mean")
}

fn swept(r: &RunResult, point: usize, path: &str) -> f64 {
    r.points[point]
        .point
        .assignments
        .iter()
        .find(|(p, _)| p == path)
        .unwrap_or_else(|| panic!("point {point} does not sweep {path}"))
        .1
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn every_scenario_parses_validates_and_runs() {
    let found = files();
    let stems: Vec<&str> = found.iter().map(|(s, _)| s.as_str()).collect();
    for want in EXPECTED {
        assert!(
            stems.contains(want),
            "missing scenarios/discrepancy/{want}.toml"
        );
    }
    for (stem, text) in &found {
        let mut sc = Scenario::parse(&format!("{stem}.toml"), text)
            .unwrap_or_else(|e| panic!("{stem}: {e}"));
        assert!(sc.warnings.is_empty(), "{stem}: {:?}", sc.warnings);
        assert!(sc.analysis.estimators.len() >= 2, "{stem}: one estimator");
        assert!(text.contains(&format!("magsonde run scenarios/discrepancy/{stem}.toml")));
        let points = sc.points().unwrap_or_else(|e| panic!("{stem}: {e}"));
        assert!(points.len() >= 2, "{stem}: no sweep");
        sc.override_monte_carlo(Some(20), None).unwrap();
        let r = run_scenario(&sc);
        assert_eq!(r.points.len(), points.len());
        for x in r.rows() {
            // No hypothesis here makes a fit fail.
            assert_eq!(
                (x.n, x.n_failed),
                (20, 0),
                "{stem}: {}.{}",
                x.estimator,
                x.quantity
            );
            assert!(x.mean.unwrap().is_finite());
        }
    }
}

#[test]
fn rolloff_ratio_is_the_filter_gain_and_falls_with_spin_rate() {
    for stem in [
        "a-rolloff-first-order",
        "a-rolloff-second-order",
        "frequency-rolloff",
    ] {
        let r = run_scenario(&noise_free(stem));
        // Group the points by cutoff (the first-order files sweep it too).
        let mut by_cutoff: Vec<(f64, Vec<(f64, f64)>)> = Vec::new();
        for (i, p) in r.points.iter().enumerate() {
            let fc = p
                .point
                .assignments
                .iter()
                .find(|(k, _)| k == "sensor.bandwidth.cutoff_hz")
                .map_or(16.0, |x| x.1);
            let ratio = mean(&r, i, "sine3", "ratio");
            assert!(
                (ratio - p.filter.spin_gain).abs() < tol::RATIO_ABS,
                "{stem} point {i}: ratio {ratio} vs |H| {}",
                p.filter.spin_gain
            );
            let f = swept(&r, i, "experiment.spin_hz");
            match by_cutoff.iter_mut().find(|(c, _)| *c == fc) {
                Some((_, v)) => v.push((f, ratio)),
                None => by_cutoff.push((fc, vec![(f, ratio)])),
            }
        }
        for (fc, mut v) in by_cutoff {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            assert!(v.len() >= 5, "{stem}");
            for w in v.windows(2) {
                assert!(w[1].1 < w[0].1, "{stem} fc {fc}: {w:?} does not fall");
            }
        }
    }
    // The report's 0.847 at 10 Hz for a 16 Hz first-order sensor.
    let r = run_scenario(&noise_free("frequency-rolloff"));
    let i = (0..r.points.len())
        .find(|&i| (swept(&r, i, "experiment.spin_hz") - 10.0).abs() < 1e-9)
        .expect("10 Hz point");
    let analog = 1.0 / (1.0 + (10.0f64 / 16.0).powi(2)).sqrt();
    assert!((mean(&r, i, "sine3", "ratio") - analog).abs() < 2e-3);
}

#[test]
fn mount_error_ratio_is_tan_ratio_and_flat_in_spin_rate() {
    let nominal = 75f64.to_radians().tan();
    for stem in ["frequency-mount", "b-mount-error"] {
        let r = run_scenario(&noise_free(stem));
        let mut ratios = Vec::new();
        for i in 0..r.points.len() {
            let true_mount = r.points[i]
                .point
                .assignments
                .iter()
                .find(|(k, _)| k == "sensor.true_mount_deg")
                .map_or(72.4, |x| x.1);
            let want = true_mount.to_radians().tan() / nominal;
            let got = mean(&r, i, "sine3", "ratio");
            assert!(
                (got - want).abs() < tol::RATIO_ABS,
                "{stem} {i}: {got} vs {want}"
            );
            ratios.push((true_mount, got));
        }
        // Flat in f: equal ratios at equal true mount, whatever the spin rate.
        for a in &ratios {
            for b in ratios.iter().filter(|b| b.0 == a.0) {
                assert!((a.1 - b.1).abs() < tol::RATIO_ABS, "{stem}: {a:?} vs {b:?}");
            }
        }
    }
}

#[test]
fn eq5_ratio_is_sf2_over_sf1() {
    let r = run_scenario(&noise_free("h-eq5-scale-factors"));
    for i in 0..r.points.len() {
        let sf2 = swept(&r, i, "sensor.scale_factor_transverse");
        for est in ["report", "sine3"] {
            let got = mean(&r, i, est, "ratio");
            assert!(
                rel(got, sf2 / 82.0) < tol::NOISE_FREE_REL,
                "{est} {i}: {got}"
            );
            assert!(rel(mean(&r, i, est, "sf_average"), 82.0) < tol::NOISE_FREE_REL);
            assert!(rel(mean(&r, i, est, "sf_amplitude"), sf2) < tol::NOISE_FREE_REL);
        }
    }
}

/// Ordinary least squares of y on x with an intercept: (intercept, slope).
/// Written out here (centred sums) so that the check does not share code with
/// magsonde-est's QR fit.
fn ols(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let slope = sxy / sxx;
    (my - slope * mx, slope)
}

#[test]
fn angle_offset_gives_the_ols_of_the_true_regressors() {
    let r = run_scenario(&noise_free("g-spin-axis-alignment"));
    let angles = ANGLE_SETS
        .iter()
        .find(|(n, _)| *n == "arl-mr-524-table-2")
        .unwrap()
        .1;
    let (b, sf, m, t2) = (88.77, 82.0, 0.46, 75f64.to_radians());
    let cos_nom: Vec<f64> = angles.iter().map(|a| a.to_radians().cos()).collect();
    let sin_nom: Vec<f64> = angles.iter().map(|a| a.to_radians().sin().abs()).collect();
    let mut seen_nonzero = false;
    for i in 0..r.points.len() {
        let d = swept(&r, i, "experiment.angle_offset_deg");
        let tr = |a: f64| (a + d).to_radians();
        let avg: Vec<f64> = angles
            .iter()
            .map(|&a| b + sf * m * t2.cos() * tr(a).cos())
            .collect();
        let amp: Vec<f64> = angles
            .iter()
            .map(|&a| sf * m * t2.sin() * tr(a).sin().abs())
            .collect();
        let (b_pred, s_avg) = ols(&cos_nom, &avg);
        let (_, s_amp) = ols(&sin_nom, &amp);
        let sf_avg = s_avg / (m * t2.cos());
        let sf_amp = s_amp / (m * t2.sin());
        for est in ["report", "sine3"] {
            let got = [
                mean(&r, i, est, "bias"),
                mean(&r, i, est, "sf_average"),
                mean(&r, i, est, "sf_amplitude"),
                mean(&r, i, est, "ratio"),
            ];
            let want = [b_pred, sf_avg, sf_amp, sf_amp / sf_avg.abs()];
            for (g, w) in got.iter().zip(want) {
                assert!(
                    rel(*g, w) < tol::NOISE_FREE_REL,
                    "{est} δ = {d}: {got:?} vs {want:?}"
                );
            }
        }
        if d == 0.0 {
            assert!(rel(sf_amp, sf) < tol::NOISE_FREE_REL && rel(sf_avg, sf) < tol::NOISE_FREE_REL);
        } else {
            seen_nonzero = true;
            // The offset really moves the amplitude line (the intercept of
            // |sin(θm + δ)| near 0° and 180°).
            assert!(rel(sf_amp, sf) > 1e-4, "δ = {d}: {sf_amp}");
        }
    }
    assert!(seen_nonzero);
}

#[test]
fn plain_mean_over_partial_cycles_leaks_the_sinusoid() {
    let r = run_scenario(&noise_free("f-noninteger-cycles"));
    for i in 0..r.points.len() {
        let cycles = swept(&r, i, "experiment.cycles");
        let whole = mean(&r, i, "report", "sf_average");
        let plain = mean(&r, i, "mean_all", "sf_average");
        // The whole-cycle window is exact at any length.
        assert!(
            rel(whole, 82.0) < tol::NOISE_FREE_REL,
            "cycles {cycles}: {whole}"
        );
        if (cycles - cycles.round()).abs() < 1e-9 {
            assert!(rel(plain, whole) < tol::NOISE_FREE_REL, "cycles {cycles}");
        } else if (cycles - 1.5).abs() < 1e-9 && swept(&r, i, "experiment.roll_phase_deg") == 0.0 {
            assert!(
                rel(plain, whole) > tol::LEAKAGE_MIN_REL,
                "cycles {cycles}: {plain}"
            );
        }
    }
}
