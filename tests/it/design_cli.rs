//! `magsonde design` end to end: predictions, Monte Carlo checks, files, bad input.

use std::process::{Command, Output};

/// Named tolerances of these tests.
mod tol {
    /// The table-2 predictions against numpy (values printed with 17 digits in JSON).
    pub const PRED_RTOL: f64 = 1e-10;
    /// |z| of a Monte Carlo sd against the prediction without quantization
    /// (seeded run of 1000 trials; 4 MC errors over 21 checks).
    pub const MC_Z: f64 = 4.0;
    /// Monte Carlo rejection rates against their prediction, in binomial MC
    /// errors (the ratio power linearizes the ratio: allow more than 3).
    pub const RATE_Z: f64 = 4.0;
}

fn magsonde(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magsonde"))
        .args(args)
        .output()
        .expect("run magsonde")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = magsonde(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn design<'a>(r: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    r["designs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"].as_str().unwrap().starts_with(name))
        .unwrap_or_else(|| panic!("no design {name}"))
}

#[test]
fn predictions_and_monte_carlo_without_quantization() {
    // LSB 0: the linear theory is exact, so every Monte Carlo sd must agree.
    let r = json(&["design", "--json", "--lsb", "0", "--verify-trials", "1000"]);
    let t2 = design(&r, "arl-mr-524-table-2");
    // numpy: sigma 0.5, no quantization (crates/magsonde-est/tests/it/design.rs script with sig2 = 0.25).
    let se_b = f(&t2["prediction"]["se_bias"]);
    let expect_b = 0.1669599166053484 * (0.25f64 / (0.25 + 1.0 / 12.0)).sqrt();
    assert!(
        ((se_b - expect_b) / expect_b).abs() < tol::PRED_RTOL,
        "{se_b}"
    );
    let mut checked = 0;
    for d in r["designs"].as_array().unwrap() {
        let mc = &d["mc"];
        for key in ["se_bias", "se_sf_avg", "se_sf_amp"] {
            let z = f(&mc[key]["z"]);
            assert!(z.abs() < tol::MC_Z, "{} {key}: z = {z}", d["name"]);
            checked += 1;
        }
        for (key, rate) in [("curvature_average", "curvature"), ("eq4_vs_eq5", "eq5")] {
            let m = &mc[key];
            let (p, e, pred) = (f(&m["mc"]), f(&m["mc_error"]), f(&m["predicted"]));
            let err = e.max(1.0 / 1000.0);
            assert!(
                ((p - pred) / err).abs() < tol::RATE_Z,
                "{} {rate}: MC {p} ± {e}, predicted {pred}",
                d["name"]
            );
        }
    }
    assert_eq!(checked, 7 * 3);
    // The noncentral-t power is closer to the Monte Carlo than the normal
    // approximation, which ignores that se(R) is estimated (summed over designs).
    let (mut d_t, mut d_n) = (0.0, 0.0);
    for d in r["designs"].as_array().unwrap() {
        let mc = f(&d["mc"]["eq4_vs_eq5"]["mc"]);
        d_t += (f(&d["eq4_vs_eq5_power"]) - mc).abs();
        d_n += (f(&d["eq4_vs_eq5_power_normal"]) - mc).abs();
    }
    assert!(
        d_t < d_n,
        "noncentral t off by {d_t} in total, normal by {d_n}"
    );
    // The optimal designs beat the report's table-2 design on their criteria.
    let dopt = design(&r, "D-optimal");
    let aopt = design(&r, "A-optimal");
    assert!(f(&dopt["prediction"]["log_det"]) > f(&t2["prediction"]["log_det"]));
    assert!(f(&aopt["prediction"]["a_value"]) < f(&t2["prediction"]["a_value"]));
    // The frequency plan reaches its power, in prediction and by Monte Carlo.
    let fr = &r["frequency"];
    assert!(f(&fr["plan"]["power"]) >= 0.95);
    let mp = &fr["mc_power"];
    assert!(f(&mp["mc"]) + tol::RATE_Z * f(&mp["mc_error"]).max(1.0 / 1000.0) >= 0.95);
    let size = &fr["mc_size"];
    assert!((f(&size["mc"]) - 0.05).abs() < tol::RATE_Z * (0.05f64 * 0.95 / 1000.0).sqrt());
}

#[test]
fn table_and_files() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("d");
    let out = magsonde(&[
        "design",
        "--verify-trials",
        "50",
        "--records",
        "8",
        "--interior",
        "2",
        "--out",
        out_dir.to_str().unwrap(),
        "--format",
        "svg",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "arl-mr-524-table-2",
        "D-optimal N=8",
        "A-optimal N=8",
        "extremes + 2 interior N=8",
        "Frequency plan",
        "Monte Carlo check",
    ] {
        assert!(text.contains(needle), "missing {needle} in\n{text}");
    }
    for file in ["design.json", "design_se.svg", "frequency_power.svg"] {
        let p = out_dir.join(file);
        assert!(
            p.metadata().map(|m| m.len() > 100).unwrap_or(false),
            "{file}"
        );
    }
    // report.html: the same table, both figures embedded, design.json inside.
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    crate::html_check::check_well_formed(&html);
    crate::html_check::check_self_contained(&html);
    assert_eq!(html.matches(" src=\"data:image/svg+xml;base64,").count(), 2);
    let design_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("design.json")).unwrap())
            .unwrap();
    assert_eq!(crate::html_check::embedded_json(&html), design_json);
    for line in text.lines().filter(|l| l.contains("N=8")) {
        let esc = line
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;");
        assert!(html.contains(&esc), "report.html lacks the row `{line}`");
    }
    // Orthogonal sensor: no Sf_avg, no ratio, no frequency plan.
    let r = json(&[
        "design",
        "--json",
        "--sensor",
        "orthogonal",
        "--verify-trials",
        "0",
    ]);
    assert!(r["frequency"].is_null());
    let d = design(&r, "D-optimal");
    assert!(d["prediction"]["se_sf_avg"].is_null());
    assert!(d["mc"].is_null());
}

#[test]
fn mount_error_gives_the_matching_cutoff() {
    let r = json(&[
        "design",
        "--json",
        "--verify-trials",
        "0",
        "--mount-error-deg",
        "-2.5",
    ]);
    let fc = f(&r["frequency"]["cutoff_hz"]);
    let ratio = 72.5f64.to_radians().tan() / 75f64.to_radians().tan();
    let g = 1.0 / (1.0 + (10.0 / fc).powi(2)).sqrt();
    assert!((g - ratio).abs() < 1e-12, "fc {fc}");
}

#[test]
fn bad_input_is_exit_2() {
    let cases: &[&[&str]] = &[
        &["design", "--records", "2"],
        &["design", "--sigma", "-1"],
        &["design", "--sigma", "0", "--lsb", "0"],
        &["design", "--field", "nan"],
        &["design", "--mount-deg", "90"],
        &["design", "--interior", "11"],
        &["design", "--mount-error-deg", "2.5"],
        &["design", "--cutoff-hz", "0"],
        &["design", "--sf-ratio", "0"],
        &["design", "--grid-step", "0"],
        &["design", "--cutoff-hz", "16", "--mount-error-deg", "1"],
    ];
    for args in cases {
        let out = magsonde(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn narrow_rate_range_plan_power_holds_by_monte_carlo() {
    // Rates within [0.5, 0.7] fc: the roll-off changes R little, so the plan needs
    // repeats and its power is near 0.95, where the check is informative.
    let trials = 400.0;
    let r = json(&[
        "design",
        "--json",
        "--verify-trials",
        "400",
        "--rate-lo",
        "0.5",
        "--rate-hi",
        "0.7",
    ]);
    let fr = &r["frequency"];
    let plan = &fr["plan"];
    let predicted = f(&plan["power"]);
    assert!((0.95..0.99).contains(&predicted), "{predicted}");
    assert!(f(&plan["repeats"]) > 1.0);
    let mc = f(&fr["mc_power"]["mc"]);
    let err = (predicted * (1.0 - predicted) / trials).sqrt();
    assert!(
        ((mc - predicted) / err).abs() < tol::RATE_Z,
        "MC {mc}, predicted {predicted}"
    );
}

/// A scenario for the engine checks: the DS2 sensor with per-sample noise
/// `sigma` and an 8-bit ADC (LSB 1), short records (4 cycles at 400 Hz:
/// 160 samples) so that the debug-build test stays fast.
fn scenario_text(sigma: f64, level: &str, amplitude: &str) -> String {
    format!(
        r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
bandwidth = {{ model = "first_order", cutoff_hz = 100.0 }}
noise = {{ sigma = {sigma} }}
adc = {{ bits = 8, min = 0.0, max = 256.0 }}

[experiment]
field = 0.46
angles_deg = {{ set = "arl-mr-524-table-2" }}
spin_hz = 10.0
sample_rate_hz = 400.0
cycles = 4
warmup_samples = 40
roll_phase_deg = "random"

[[analysis.estimator]]
level = "{level}"
amplitude = "{amplitude}"
"#
    )
}

fn write_scenario(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_owned()
}

fn engine_z(d: &serde_json::Value, key: &str, field: &str) -> Option<f64> {
    d["engine"][key].get(field).map(f)
}

#[test]
fn scenario_engine_check_holds_with_a_dithered_quantizer() {
    // sigma 0.5 per sample against LSB 1: the noise dithers the ADC, so the
    // per-sample -> record mapping and the pilot-based predictions must hold
    // in the time-series engine. (level, amplitude, theory of the amplitude?)
    let dir = tempfile::tempdir().unwrap();
    let trials = 300.0;
    for (level, amplitude, amp_theory) in [("mean", "p2p", false), ("sine3", "sine3", true)] {
        let file = write_scenario(
            dir.path(),
            &format!("{level}-{amplitude}.toml"),
            &scenario_text(0.5, level, amplitude),
        );
        let r = json(&[
            "design",
            "--json",
            "--scenario",
            &file,
            "--verify-trials",
            "300",
            "--pilot-records",
            "300",
            "--interior",
            "2",
            "--rate-lo",
            "0.55",
            "--rate-hi",
            "0.65",
        ]);
        assert_eq!(r["verify"], "engine");
        let rn = &r["record_noise"];
        // Closed form: the mean (and the sine fit's level) of N = 160 samples
        // with sigma 0.5 and LSB 1 has variance (0.25 + 1/12)/160.
        let theory = ((0.25 + 1.0 / 12.0) / 160.0f64).sqrt();
        let th = f(&rn["theory"]["average"]);
        assert!((th - theory).abs() < 1e-12, "{level}: theory {th}");
        let pilot = f(&rn["pilot_sigma_average"]);
        // Pooled over 13 angles x 300 records: relative MC error ~ 1/sqrt(2*3900).
        let rel = 1.0 / (2.0 * 13.0 * 300.0f64).sqrt();
        assert!(
            ((pilot - theory) / theory).abs() < tol::MC_Z * rel,
            "{level}: pilot {pilot} vs theory {theory}"
        );
        assert_eq!(
            rn["theory"]["amplitude"].is_null(),
            !amp_theory,
            "{amplitude}"
        );
        let designs = r["designs"].as_array().unwrap();
        assert_eq!(designs.len(), 7);
        for d in designs {
            let name = d["name"].as_str().unwrap();
            assert_eq!(f(&d["engine"]["trials"]), trials);
            for key in ["se_bias", "se_sf_avg", "se_sf_amp"] {
                let z = engine_z(d, key, "z_pilot").unwrap();
                assert!(z.abs() < tol::MC_Z, "{level} {name} {key}: z_pilot {z}");
                let zb = engine_z(d, key, "z_bias").unwrap();
                assert!(zb.abs() < tol::MC_Z, "{level} {name} {key}: z_bias {zb}");
            }
            // The mean's theory holds for the average line.
            let z = engine_z(d, "se_sf_avg", "z").unwrap();
            assert!(z.abs() < tol::MC_Z, "{level} {name}: se(Sf_avg) z {z}");
            // The amplitude is biased low (noise bias largest at 0/180 deg, the filter).
            assert!(f(&d["engine"]["se_sf_amp"]["bias"]) < 0.0, "{name}");
            // Ratio test under Eq 5 (R = 0.97): MC rejection rate against the prediction.
            let m = &d["engine"]["ratio_test_eq5"];
            let (p, pred) = (f(&m["mc"]), f(&m["predicted"]));
            let err = (pred * (1.0 - pred) / trials).sqrt().max(1.0 / trials);
            assert!(
                ((p - pred) / err).abs() < tol::RATE_Z + 1.0,
                "{level} {name}: Eq5 rejection {p}, predicted {pred}"
            );
        }
        // The frequency plan, checked by the engine: power and size.
        let fr = &r["frequency"];
        let e = &fr["engine"];
        assert_eq!(f(&e["trials"]), trials);
        let pw = f(&fr["plan"]["power"]);
        assert!(pw >= 0.95, "{pw}");
        let mc = f(&e["power"]["mc"]);
        let err = (pw * (1.0 - pw) / trials).sqrt().max(1.0 / trials);
        assert!(
            mc > pw - tol::RATE_Z * err,
            "{level}: plan power {mc} vs {pw}"
        );
        let size = f(&e["size"]["mc"]);
        assert!(
            size < 0.05 + tol::RATE_Z * (0.05f64 * 0.95 / trials).sqrt(),
            "{size}"
        );
        // The mount error gives the roll-off's ratio at the reference rate (10 Hz).
        let eps = f(&e["mount_error_deg"]);
        let ratio = (75f64 + eps).to_radians().tan() / 75f64.to_radians().tan();
        assert!((ratio - 1.0 / (1.0 + (10.0f64 / 16.0).powi(2)).sqrt()).abs() < 1e-9);
        assert!(!fr["rate_noise"].as_array().unwrap().is_empty());
    }
}

#[test]
fn scenario_theory_fails_without_dither() {
    // sigma 0.05 per sample against LSB 1: records without spin signal
    // (0 and 180 deg) round to the same code in every trial. The design
    // theory's se(b) must be flagged as failing, in the JSON and the table.
    let dir = tempfile::tempdir().unwrap();
    let file = write_scenario(dir.path(), "low.toml", &scenario_text(0.05, "mean", "p2p"));
    let args = [
        "design",
        "--scenario",
        &file,
        "--verify-trials",
        "200",
        "--pilot-records",
        "200",
        "--interior",
        "0",
        "--rate-lo",
        "0.5",
        "--rate-hi",
        "0.7",
    ];
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let r = json(&with_json);
    let fails: Vec<&str> = r["designs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| !d["engine"]["se_bias"]["holds"].as_bool().unwrap())
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert!(!fails.is_empty(), "no design fails");
    let z = f(&design(&r, "D-optimal")["engine"]["se_bias"]["z"]);
    assert!(z.abs() > 3.0, "D-optimal se(b) z {z}");
    let out = magsonde(&args);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in ["Record noise from", "Engine check", "FAILS", "mount error"] {
        assert!(text.contains(needle), "missing {needle} in\n{text}");
    }
}

#[test]
fn scenario_bad_input_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let good = write_scenario(dir.path(), "ok.toml", &scenario_text(0.5, "mean", "p2p"));
    let bad = write_scenario(
        dir.path(),
        "bad.toml",
        &scenario_text(0.5, "mean", "p2p").replace("cycles = 4", "cycles = -4"),
    );
    let missing = dir.path().join("missing.toml");
    let missing = missing.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["design", "--verify", "engine"], "--scenario"),
        (
            &["design", "--scenario", &good, "--sigma", "0.5"],
            "--sigma",
        ),
        (&["design", "--scenario", missing], "missing.toml"),
        (&["design", "--scenario", &bad], "experiment.cycles"),
        (
            &["design", "--scenario", &good, "--pilot-records", "5"],
            "--pilot-records",
        ),
    ];
    for (args, needle) in cases {
        let out = magsonde(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
