//! Property-based fuzzing inside `cargo test`: arbitrary input into the
//! parsing and estimation entry points never panics, and an `Ok` result never
//! holds a NaN or an infinity.
//!
//! - [`Scenario::parse`] on arbitrary text, on TOML-ish text assembled from
//!   real keys and hostile values, and on the example scenario with random
//!   edits;
//! - `ols::fit_line`, `reduce::reduce_record` and `calib::calibrate` on
//!   arbitrary `f64` data (NaN, ±inf, huge and subnormal values included).
//!
//! The coverage-guided fuzzers of the same entry points are in `fuzz/`
//! (docs/reliability.md).

use magsonde_est::calib::{CalRecord, CalibrationConfig, SensorGeometry, calibrate};
use magsonde_est::ols::{FitConfig, fit_line};
use magsonde_est::outliers::OutlierPolicy;
use magsonde_est::reduce::{Reduction, ReductionConfig, Series, reduce_record};
use magsonde_mc::scenario::Scenario;
use proptest::prelude::*;

/// The non-finite tokens in a `Debug` rendering (`NaN`, `inf`, `-inf`).
fn nonfinite(debug: &str) -> bool {
    debug
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|t| t == "NaN" || t == "inf")
}

/// Any f64, with the hostile ones over-represented.
fn hostile_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3..1e3f64,
        1 => prop::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(f64::MAX),
        1 => Just(f64::MIN_POSITIVE),
        1 => Just(1e300),
        1 => Just(-1e-300),
    ]
}

const KEYS: &[&str] = &[
    "bias",
    "scale_factor",
    "scale_factor_axial",
    "scale_factor_transverse",
    "mount_deg",
    "true_mount_deg",
    "tilt_deg",
    "field",
    "angles_deg",
    "spin_hz",
    "sample_rate_hz",
    "cycles",
    "samples",
    "warmup_samples",
    "records_per_angle",
    "roll_phase_deg",
    "jitter_s",
    "model",
    "cutoff_hz",
    "damping",
    "order",
    "oversample",
    "settle_s",
    "sigma",
    "density",
    "bits",
    "min",
    "max",
    "lsb",
    "trials",
    "seed",
    "path",
    "values",
    "from",
    "to",
    "steps",
    "scale",
    "evenly",
    "set",
    "name",
    "level",
    "amplitude",
    "outliers",
    "joint",
    "significant_digits",
    "block_size",
];
const HEADERS: &[&str] = &[
    "[sensor]",
    "[sensor.bandwidth]",
    "[sensor.noise]",
    "[sensor.adc]",
    "[experiment]",
    "[monte_carlo]",
    "[monte_carlo.adaptive]",
    "[[analysis.estimator]]",
    "[sweep]",
    "[[sweep.param]]",
    "[experiment.angles_deg]",
];
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1.5",
    "4294967296",
    "18446744073709551615",
    "-9223372036854775808",
    "\"first_order\"",
    "\"butterworth\"",
    "\"random\"",
    "\"x\"",
    "[]",
    "[0.0, 90.0]",
    "[nan]",
    "{ evenly = 3 }",
    "{ evenly = 0 }",
    "{ set = \"arl-mr-524-table-1\" }",
    "true",
    "\"experiment.spin_hz\"",
    "\"sensor.bandwidth.cutoff_hz\"",
    "[1.0, -1.0]",
    "\"log\"",
    "\"tukey\"",
    "\"manual:0\"",
    "\"sine4\"",
    "1e-300",
    "2",
    "8",
    "33",
    "\"\"",
];

fn tomlish() -> impl Strategy<Value = String> {
    let line = prop_oneof![
        1 => prop::sample::select(HEADERS).prop_map(str::to_owned),
        4 => (prop::sample::select(KEYS), prop::sample::select(VALUES))
            .prop_map(|(k, v)| format!("{k} = {v}")),
        1 => "[ -~]{0,20}",
    ];
    prop::collection::vec(line, 0..40).prop_map(|l| l.join("\n"))
}

const EXAMPLE: &str = include_str!("../../../../scenarios/example.toml");

fn check_scenario(text: &str) {
    if let Ok(sc) = Scenario::parse("fuzz.toml", text) {
        // A validated scenario must expand (or fail cleanly) and serialize.
        let small = sc.sweep.as_ref().is_none_or(|s| s.len() <= 64);
        if small {
            let _ = sc.points();
        }
        let _ = sc.resolved_toml();
        let _ = sc.experiment.record_angles();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn scenario_parse_arbitrary_text_never_panics(text in "\\PC{0,200}") {
        check_scenario(&text);
    }

    #[test]
    fn scenario_parse_tomlish_never_panics(text in tomlish()) {
        check_scenario(&text);
    }

    #[test]
    fn scenario_parse_edited_example_never_panics(
        edits in prop::collection::vec((0usize..4000, prop::sample::select(VALUES)), 1..4),
    ) {
        let mut text = EXAMPLE.to_owned();
        for (at, v) in edits {
            let mut at = at % (text.len() + 1);
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            text.insert_str(at, v);
        }
        check_scenario(&text);
    }

    #[test]
    fn fit_line_never_panics_or_returns_nan(
        xy in prop::collection::vec((hostile_f64(), hostile_f64()), 0..30),
        level in prop_oneof![Just(0.95), hostile_f64()],
    ) {
        let (x, y): (Vec<f64>, Vec<f64>) = xy.into_iter().unzip();
        let cfg = FitConfig { conf_level: level, ..FitConfig::default() };
        if let Ok(fit) = fit_line(&x, &y, &cfg) {
            let d = format!("{fit:?}");
            prop_assert!(!nonfinite(&d), "Ok fit with a non-finite value: {d}");
        }
    }

    #[test]
    fn reduce_record_never_panics_or_returns_nan(
        samples in prop::collection::vec(hostile_f64(), 0..400),
        fs in prop_oneof![3 => 1.0..1e4f64, 1 => hostile_f64()],
        spin in prop_oneof![3 => 0.1..100.0f64, 1 => hostile_f64()],
        t0 in prop_oneof![3 => Just(0.0), 1 => hostile_f64()],
        level in prop::sample::select(&[Reduction::Mean, Reduction::MeanAll, Reduction::Midrange, Reduction::Sine3, Reduction::Sine4, Reduction::PeakToPeak][..]),
        amplitude in prop::sample::select(&[Reduction::PeakToPeak, Reduction::Rms, Reduction::Sine3, Reduction::Sine4, Reduction::Mean][..]),
    ) {
        if let Ok(series) = Series::with_t0(&samples, fs, t0) {
            let cfg = ReductionConfig { level, amplitude, ..ReductionConfig::new(spin) };
            if let Ok(r) = reduce_record(&series, &cfg) {
                let d = format!("{r:?}");
                prop_assert!(!nonfinite(&d), "Ok reduction with a non-finite value: {d}");
            }
        }
    }

    #[test]
    fn calibrate_never_panics_or_returns_nan(
        recs in prop::collection::vec((hostile_f64(), hostile_f64(), hostile_f64()), 0..16),
        field in prop_oneof![3 => Just(0.46), 1 => hostile_f64()],
        mount in prop_oneof![2 => Just(75.0), 1 => hostile_f64(), 1 => Just(90.0)],
        inclined in any::<bool>(),
        policy in prop::sample::select(&["none", "bonferroni", "huber", "tukey", "manual:1"][..]),
    ) {
        let records: Vec<CalRecord> = recs
            .into_iter()
            .map(|(a, b, c)| CalRecord { angle_deg: a, average: b, amplitude: c })
            .collect();
        let policy: OutlierPolicy = policy.parse().expect("policy");
        let cfg = CalibrationConfig {
            field,
            geometry: if inclined { SensorGeometry::Inclined { mount_deg: mount } } else { SensorGeometry::Orthogonal },
            fit: FitConfig::default(),
            average_outliers: policy.clone(),
            amplitude_outliers: policy,
        };
        if let Ok(cal) = calibrate(&records, &cfg) {
            let d = format!("{cal:?}");
            prop_assert!(!nonfinite(&d), "Ok calibration with a non-finite value: {d}");
        }
    }
}

/// The inputs the coverage-guided fuzzers found (docs/reliability.md), kept
/// as regression cases: each must now be a clean `Err`.
#[test]
fn fuzzer_findings_are_errors() {
    // fit_line: finite y up to 2e307; the residual sum of squares overflowed
    // and a NaN t statistic panicked inside statrs' incomplete beta.
    let x = [
        -1.0757004002145691e-11,
        -2.7049442424493675e-11,
        -2.7049442424493675e-11,
    ];
    let y = [
        -2.7049442424493675e-11,
        -2.053527237860232e307,
        -1.5070465572829956e231,
    ];
    assert!(fit_line(&x, &y, &FitConfig::default()).is_err());

    // fit_line: data of 1e-160 have a residual variance that underflows to
    // a subnormal number; the influence diagnostics were infinite.
    let y = [1e-160, 3e-160, 2e-160, 5e-160];
    assert!(fit_line(&[0.0, 1.0, 2.0, 3.0], &y, &FitConfig::default()).is_err());

    // reduce_record: the standard error of mean_all of ±1e300 samples was inf.
    let samples: Vec<f64> = (0..64)
        .map(|i| if i % 3 == 0 { 1e300 } else { -1e300 })
        .collect();
    let series = Series::new(&samples, 100.0).unwrap();
    let cfg = ReductionConfig {
        level: Reduction::MeanAll,
        amplitude: Reduction::Rms,
        ..ReductionConfig::new(10.0)
    };
    assert!(reduce_record(&series, &cfg).is_err());

    // calibrate: a tiny field (the fuzzer's: 1e-250 with a slope of 1e127)
    // made Sf = slope/|M| infinite.
    let records: Vec<CalRecord> = [
        (0.0, 98.5, 1.0),
        (45.0, 95.4, 25.1),
        (90.0, 88.8, 36.2),
        (135.0, 82.1, 25.0),
        (180.0, 79.0, 2.0),
    ]
    .iter()
    .map(|&(a, b, c)| CalRecord {
        angle_deg: a,
        average: b,
        amplitude: c,
    })
    .collect();
    let cfg = CalibrationConfig {
        field: 1e-310,
        geometry: SensorGeometry::Orthogonal,
        fit: FitConfig::default(),
        average_outliers: OutlierPolicy::None,
        amplitude_outliers: OutlierPolicy::None,
    };
    let r = calibrate(&records, &cfg);
    assert!(r.is_err(), "{r:?}");
}
