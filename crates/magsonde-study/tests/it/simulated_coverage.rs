//! Coverage of the recorded-experiment analysis over many simulated
//! recordings: the frequency experiment of `scenarios/recorded/rolloff.toml`
//! (a 16 Hz first-order sensor at 75°, 8-bit ADC) simulated by magsonde-sim
//! at 2, 5, 10 and 20 Hz with a new seed per recording, then analysed as a
//! user's recording would be (`analyze_recording` with the default latency,
//! which is fitted here: the discretized filter delays by about half a sample).
//!
//! The independent check of the same property is
//! `tests/reference/recording_coverage.py` on the numpy generator, which
//! writes the *analog* steady state (150 seeds: verdict 150/150, fc covered
//! 144/150). On simulate-written data the analysis model, an analog
//! first-order |H| and atan(f/fc), is not exactly the simulated filter (ZOH
//! discretized at fs = 200 Hz): over 40 seeds the fc estimate averages
//! 16.105 Hz (+0.66 %) and its 95 % interval covers 16 Hz in 31/40. The test
//! pins the verdict, bounds that bias, and guards the coverage against
//! getting worse.

use magsonde_est::calib::SensorGeometry;
use magsonde_est::rate_models::{Explanation, LatencyMode, ModelName, ParamName};
use magsonde_mc::scenario::Scenario;
use magsonde_sim::{RecordKey, Simulator};
use magsonde_study::input::SeriesRecord;
use magsonde_study::recorded::{RecordedConfig, analyze_recording};

const SCENARIO: &str = include_str!("../../../../scenarios/recorded/rolloff.toml");
const RATES_HZ: [f64; 4] = [2.0, 5.0, 10.0, 20.0];
const TRUE_FC_HZ: f64 = 16.0;
/// Recordings simulated.
const SEEDS: u64 = 40;
/// Fewest recordings whose 95 % interval must cover 16 Hz (31/40 measured;
/// see the module docs for why it is below 38).
const MIN_COVERED: usize = 27;
/// Largest accepted |mean fc − 16 Hz| / 16 Hz (0.66 % measured).
const MAX_REL_BIAS: f64 = 0.01;

/// One recording: every rate's records, as the CSV reader would give them.
fn recording(seed: u64) -> Vec<SeriesRecord> {
    let mut out = Vec::new();
    for (k, &f) in RATES_HZ.iter().enumerate() {
        let text = SCENARIO.replace("spin_hz = 10.0", &format!("spin_hz = {f}"));
        let sc = Scenario::parse("rolloff.toml", &text).unwrap();
        let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone()).unwrap();
        for (i, &angle) in sc.experiment.record_angles().iter().enumerate() {
            let mut rng = RecordKey::new(seed, k as u64, 0, i as u64).rng();
            let rec = sim
                .simulate_record(sc.experiment.true_angle_deg(angle), &mut rng)
                .unwrap();
            let n = rec.output.len();
            out.push(SeriesRecord {
                record: out.len() as u64,
                id: out.len().to_string(),
                angle_deg: angle,
                spin_hz: Some(f),
                t_s: rec.t_s.clone(),
                output: rec.output.clone(),
                first_line: 2,
                lines: (0..n as u64).map(|j| j + 2).collect(),
                roll_rad: Some(rec.roll_rad.clone()),
                file: "simulated.csv".into(),
            });
        }
    }
    out
}

#[test]
fn simulated_rolloff_recordings_give_rolloff_and_cover_the_cutoff() {
    let mut estimates = Vec::new();
    // The default latency (auto) is fitted: phases at 4 rates.
    let cfg = RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 75.0 });
    let mut rolloff = 0;
    let mut covered = 0;
    for seed in 0..SEEDS {
        let a = analyze_recording(&recording(1000 + seed), &cfg).unwrap();
        let freq = a.frequency.as_ref().unwrap();
        assert_eq!(
            freq.latency.mode,
            LatencyMode::Estimated,
            "{:?}",
            freq.latency
        );
        if freq.verdict.explanation == Explanation::Rolloff {
            rolloff += 1;
        }
        let fc = freq
            .model(ModelName::FirstOrder)
            .unwrap()
            .params
            .get(ParamName::CutoffHz)
            .unwrap();
        if let [Some(lo), Some(hi)] = fc.ci
            && lo <= TRUE_FC_HZ
            && TRUE_FC_HZ <= hi
        {
            covered += 1;
        }
        estimates.extend(fc.estimate);
    }
    let mean = estimates.iter().sum::<f64>() / estimates.len() as f64;
    println!(
        "fc: mean {mean:.4} Hz over {SEEDS} recordings; its interval covers {TRUE_FC_HZ} Hz in {covered}"
    );
    assert_eq!(
        rolloff, SEEDS as usize,
        "verdict rolloff in {rolloff}/{SEEDS}"
    );
    assert!(
        ((mean - TRUE_FC_HZ) / TRUE_FC_HZ).abs() < MAX_REL_BIAS,
        "mean fc {mean} Hz"
    );
    assert!(
        covered >= MIN_COVERED,
        "the first-order fc interval covers {TRUE_FC_HZ} Hz in {covered}/{SEEDS}"
    );
}
