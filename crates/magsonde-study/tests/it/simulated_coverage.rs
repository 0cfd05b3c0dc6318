//! Coverage of the recorded-experiment analysis over many simulated
//! recordings: the frequency experiment of `scenarios/recorded/rolloff.toml`
//! (a 16 Hz first-order *analog* sensor at 75°, 8-bit ADC, `discretization =
//! "analog"`) simulated by magsonde-sim at 2, 5, 10 and 20 Hz with a new seed
//! per recording, then analysed as a user's recording would be
//! (`analyze_recording`).
//!
//! The simulator writes the analog filter's exact output at the sampling
//! instants, which is what the analysis models (analog |H| and atan(f/fc)), so
//! the chosen model's 95 % interval of fc must cover 16 Hz in 95 ± 2 % of the
//! recordings (JCGM 101's check of a coverage interval by simulation). Before
//! the analog output (the zero-order-hold recursion at fs = 200 Hz) the same
//! check covered 16 Hz in 31/40: the hold's O(T²) gain error biased fc by
//! +0.66 %. The independent check on the numpy generator is
//! `tests/reference/recording_coverage.py`.

use magsonde_est::calib::SensorGeometry;
use magsonde_est::rate_models::{Explanation, ParamName};
use magsonde_mc::scenario::Scenario;
use magsonde_sim::{RecordKey, Simulator};
use magsonde_study::input::SeriesRecord;
use magsonde_study::recorded::{RecordedConfig, analyze_recording};

const SCENARIO: &str = include_str!("../../../../scenarios/recorded/rolloff.toml");
const RATES_HZ: [f64; 4] = [2.0, 5.0, 10.0, 20.0];
const TRUE_FC_HZ: f64 = 16.0;
/// Recordings simulated.
const SEEDS: u64 = 200;
/// The accepted coverage of the nominal 95 % interval: 95 ± 2 % of [`SEEDS`].
const COVERED: std::ops::RangeInclusive<usize> = 186..=194;
/// Largest accepted |mean fc − 16 Hz| / 16 Hz.
const MAX_REL_BIAS: f64 = 0.002;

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

/// The default analysis (no option set) on [`SEEDS`] recordings: the verdict is
/// `rolloff` every time, and the chosen model's 95 % interval of fc covers 16 Hz in
/// 95 ± 2 % of them.
#[test]
fn simulated_rolloff_recordings_give_rolloff_and_cover_the_cutoff() {
    let cfg = RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 75.0 });
    let mut estimates = Vec::new();
    let (mut rolloff, mut covered) = (0, 0);
    for seed in 0..SEEDS {
        let a = analyze_recording(&recording(1000 + seed), &cfg).unwrap();
        let freq = a.frequency.as_ref().unwrap();
        let Some(model) = freq
            .verdict
            .model
            .filter(|_| freq.verdict.explanation == Explanation::Rolloff)
        else {
            continue;
        };
        rolloff += 1;
        let fc = freq
            .model(model)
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
        "fc: mean {mean:.4} Hz over {SEEDS} recordings; the chosen model's interval covers \
         {TRUE_FC_HZ} Hz in {covered}"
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
        COVERED.contains(&covered),
        "the fc interval covers {TRUE_FC_HZ} Hz in {covered}/{SEEDS}, expected {COVERED:?}"
    );
}
