//! The engine's fast paths against the plain pipeline: every trial's
//! estimates and intervals from the engine (streamed reductions, lean
//! calibration, or their fallbacks) equal those of buffering each record
//! (`Simulator::simulate_record`), reducing it with `reduce_record` and
//! calibrating with `calib::calibrate` — the documented reference pipeline
//! of docs/montecarlo.md — on the same random streams.

use magsonde_est::calib;
use magsonde_est::reduce::{Series, reduce_record};
use magsonde_mc::analysis;
use magsonde_mc::engine::{EngineConfig, Observer, TrialRow, run};
use magsonde_mc::scenario::Scenario;
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;

mod tol {
    /// Lean closed-form lines vs calibrate's QR fits (rounding only).
    pub const REL: f64 = 1e-9;
}

struct Rows(Vec<TrialRow>);

impl Observer for Rows {
    fn wants_trial_rows(&self) -> bool {
        true
    }
    fn trial_rows(&mut self, rows: &[TrialRow]) -> Result<(), String> {
        self.0.extend_from_slice(rows);
        Ok(())
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= tol::REL * a.abs().max(b.abs()).max(1e-300)
}

fn check(name: &str, text: &str) {
    let sc = Scenario::parse(name, text).expect("scenario");
    let points = sc.points().expect("points");
    let mut rows = Rows(Vec::new());
    run(&points, &EngineConfig::default(), &mut rows).expect("run");
    let mut it = rows.0.iter();
    let mut compared = 0;
    for (point, sc) in &points {
        let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone()).unwrap();
        let spin = sc.experiment.record.spin_hz();
        let field = sc.experiment.record.field_magnitude();
        let fs = sc.experiment.record.fs_hz();
        let angles = sc.experiment.record_angles();
        for trial in 0..sc.monte_carlo.trials {
            let cals: Vec<_> = sc
                .analysis
                .estimators
                .iter()
                .map(|est| {
                    let mut records = Vec::new();
                    for (r, &angle) in angles.iter().enumerate() {
                        let key = RecordKey::new(
                            sc.monte_carlo.seed,
                            point.index as u64,
                            trial,
                            r as u64,
                        );
                        let rec = sim
                            .simulate_record(sc.experiment.true_angle_deg(angle), &mut key.rng())
                            .unwrap();
                        let series = Series::new(&rec.output, fs).ok()?;
                        let red = reduce_record(&series, &est.reduction_config(spin)).ok()?;
                        records.push(calib::CalRecord {
                            angle_deg: angle,
                            average: red.average.value,
                            amplitude: red.amplitude.value,
                        });
                    }
                    calib::calibrate(&records, &est.calibration_config(field)).ok()
                })
                .collect();
            for (e, est) in sc.analysis.estimators.iter().enumerate() {
                for q in est.quantities() {
                    let row = it.next().expect("a row per (trial, estimator, quantity)");
                    assert_eq!(
                        (row.trial, row.quantity, &row.estimator),
                        (trial, q, &est.name)
                    );
                    let want = cals[e].as_ref().and_then(|c| analysis::extract(c, q));
                    match (row.estimate, want) {
                        (None, None) => {}
                        (Some(got), Some(want)) => {
                            let ok = close(got.value, want.value)
                                && close(got.interval.low, want.interval.low)
                                && close(got.interval.high, want.interval.high);
                            assert!(
                                ok,
                                "{name} trial {trial} {}.{q:?}: {got:?} vs {want:?}",
                                est.name
                            );
                            compared += 1;
                        }
                        (got, want) => panic!(
                            "{name} trial {trial} {}.{q:?}: {got:?} vs {want:?}",
                            est.name
                        ),
                    }
                }
            }
        }
    }
    assert!(it.next().is_none());
    assert!(compared > 0, "{name}: nothing compared");
}

#[test]
fn report_mc_lean_path_equals_calibrate() {
    let text = include_str!("../../../../scenarios/bench/report-mc.toml")
        .replace("trials = 200000", "trials = 120");
    check("report-mc.toml", &text);
}

#[test]
fn orthogonal_mean_all_exact_filter_equals_calibrate() {
    check(
        "orthogonal.toml",
        r#"
[sensor]
bias = 100.0
scale_factor = 60.0
mount_deg = 90.0
noise = { sigma = 0.3 }
bandwidth = { model = "first_order", cutoff_hz = 25.0 }
[experiment]
field = 0.5
angles_deg = { evenly = 9, from = 10.0, to = 170.0 }
spin_hz = 10.0
sample_rate_hz = 400.0
cycles = 4.5
warmup_samples = 40
roll_phase_deg = "random"
[monte_carlo]
trials = 60
[[analysis.estimator]]
name = "plain"
level = "mean_all"
[[analysis.estimator]]
name = "mid"
level = "midrange"
conf_level = 0.9
"#,
    );
}

#[test]
fn full_calibration_and_buffered_reductions_equal_calibrate() {
    // Outlier removal, joint fits and sine fits take the general paths, next
    // to a lean estimator on the same records; a noise-free sweep point
    // makes exact fits (the lean form declines them).
    check(
        "general.toml",
        r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
noise = { sigma = 0.5 }
adc = { bits = 8, max = 256.0 }
[experiment]
field = 0.46
angles_deg = { set = "arl-mr-524-table-2" }
spin_hz = 10.0
sample_rate_hz = 300.0
cycles = 3
roll_phase_deg = "random"
[monte_carlo]
trials = 25
[[analysis.estimator]]
name = "report"
[[analysis.estimator]]
name = "robust"
outliers = "bonferroni"
joint = true
[[analysis.estimator]]
name = "sine"
amplitude = "sine3"
[sweep]
param = [{ path = "sensor.noise.sigma", values = [0.5, 0.0] }]
"#,
    );
}
