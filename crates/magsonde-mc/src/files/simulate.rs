//! The files of `magsonde simulate`: the rows of `records.csv`
//! ([`RECORD_COLUMNS`], [`push_sample_row`]) and `meta.json`
//! ([`SimulateMeta`]).

use std::fmt::Write as _;

use magsonde_sim::sim::{RecordSummary, Sample, Simulator};
use magsonde_sim::spec::{RecordSpec, SensorModel};
use serde::Serialize;

use crate::scenario::Scenario;
use crate::scenario::raw::RawScenario;

/// Columns of `records.csv`, in order.
pub const RECORD_COLUMNS: &[&str] = &[
    "record",
    "angle_deg",
    "spin_hz",
    "t_s",
    "roll_rad",
    "ideal",
    "filtered",
    "noisy",
    "output",
    "clipped",
];

/// Append the records.csv line of sample `s` of record `record` (nominal
/// angle `angle_deg`, spin rate `spin_hz`) to `out`.
///
/// # Errors
/// A sample value that is not finite: the message names the record and the
/// sample, and nothing is appended.
pub fn push_sample_row(
    record: usize,
    angle_deg: f64,
    spin_hz: f64,
    s: &Sample,
    out: &mut String,
) -> Result<(), String> {
    let values = [s.t_s, s.roll_rad, s.ideal, s.filtered, s.noisy, s.output];
    if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
        return Err(format!(
            "record {record} sample {} is not finite ({bad}); nothing was written",
            s.index
        ));
    }
    // Writing into a String cannot fail.
    let _ = writeln!(
        out,
        "{record},{angle_deg},{spin_hz},{},{},{},{},{},{},{}",
        s.t_s,
        s.roll_rad,
        s.ideal,
        s.filtered,
        s.noisy,
        s.output,
        u8::from(s.clipped)
    );
    Ok(())
}

/// One record of meta.json: its angles, roll phase, sample counts and the
/// truth it was simulated with.
#[derive(Debug, Clone, Serialize)]
pub struct RecordMeta {
    record: usize,
    angle_deg: f64,
    true_angle_deg: f64,
    roll_phase_rad: f64,
    samples: usize,
    clipped_count: usize,
    ideal_dc: f64,
    ideal_amplitude: f64,
    filtered_dc: f64,
    filtered_amplitude: f64,
}

impl RecordMeta {
    /// Record `record` at nominal `angle_deg`, simulated at `true_angle_deg`
    /// by `sim` with the outcome `summary`.
    pub fn new(
        sim: &Simulator,
        record: usize,
        angle_deg: f64,
        true_angle_deg: f64,
        summary: &RecordSummary,
    ) -> Self {
        RecordMeta {
            record,
            angle_deg,
            true_angle_deg,
            roll_phase_rad: summary.roll_phase_rad,
            samples: summary.samples,
            clipped_count: summary.clipped_count,
            ideal_dc: sim.ideal_dc_level(true_angle_deg),
            ideal_amplitude: sim.ideal_amplitude(true_angle_deg),
            filtered_dc: sim.filtered_dc_level(true_angle_deg),
            filtered_amplitude: sim.filtered_amplitude(true_angle_deg),
        }
    }
}

/// meta.json of `magsonde simulate`.
#[derive(Debug, Serialize)]
pub struct SimulateMeta<'a> {
    program: &'static str,
    version: &'a str,
    scenario_file: &'a str,
    seed: u64,
    trial: u64,
    rng: &'static str,
    warnings: &'a [String],
    scenario_resolved: &'a RawScenario,
    sensor: &'a SensorModel,
    record_spec: &'a RecordSpec,
    filter_gain_at_spin: f64,
    filter_phase_rad_at_spin: f64,
    analog_gain_at_spin: Option<f64>,
    analog_phase_rad_at_spin: Option<f64>,
    records: Vec<RecordMeta>,
}

impl<'a> SimulateMeta<'a> {
    /// The metadata of the records of `scenario` (read from `file`)
    /// simulated by `sim` with `seed` and `trial`, by program `version`.
    pub fn new(
        version: &'a str,
        scenario: &'a Scenario,
        file: &'a str,
        sim: &Simulator,
        seed: u64,
        trial: u64,
        records: Vec<RecordMeta>,
    ) -> Self {
        let spin = sim.spin_response();
        let analog = sim
            .analog_filter_response(scenario.experiment.record.spin_hz())
            .ok();
        SimulateMeta {
            program: "magsonde",
            version,
            scenario_file: file,
            seed,
            trial,
            rng: "Xoshiro256++ seeded by SplitMix64 from (seed, sweep point 0, trial, record)",
            warnings: &scenario.warnings,
            scenario_resolved: scenario.resolved(),
            sensor: &scenario.sensor,
            record_spec: &scenario.experiment.record,
            filter_gain_at_spin: spin.gain,
            filter_phase_rad_at_spin: spin.phase_rad,
            analog_gain_at_spin: analog.map(|r| r.gain),
            analog_phase_rad_at_spin: analog.map(|r| r.phase_rad),
            records,
        }
    }
}

/// Why [`write_records`] stopped.
#[derive(Debug, thiserror::Error)]
pub enum WriteRecordsError {
    /// The writer failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] magsonde_sim::SimError),
    /// A sample that is not finite ([`push_sample_row`]).
    #[error("{0}")]
    Row(String),
}

/// The random stream of record `record` of trial `trial` of a simulated
/// scenario (sweep point 0): [`write_records`] draws record `record` from it,
/// and so does anything that simulates that record again (a figure of it).
#[must_use]
pub fn record_key(seed: u64, trial: u64, record: usize) -> magsonde_sim::rng::RecordKey {
    magsonde_sim::rng::RecordKey::new(seed, 0, trial, record as u64)
}

/// Simulate every record of `scenario` for (`seed`, `trial`) with `sim` and
/// write records.csv (the header, then a row per kept sample) into `w`;
/// returns each record's meta.json entry.
///
/// # Errors
/// [`WriteRecordsError`]; the writer may hold part of the file.
pub fn write_records(
    scenario: &Scenario,
    sim: &Simulator,
    seed: u64,
    trial: u64,
    w: &mut dyn std::io::Write,
) -> Result<Vec<RecordMeta>, WriteRecordsError> {
    let spin_hz = scenario.experiment.record.spin_hz();
    let angles = scenario.experiment.record_angles();
    let mut records = Vec::with_capacity(angles.len());
    writeln!(w, "{}", RECORD_COLUMNS.join(","))?;
    let mut line = String::new();
    for (i, &angle) in angles.iter().enumerate() {
        let true_angle = scenario.experiment.true_angle_deg(angle);
        let mut rng = record_key(seed, trial, i).rng();
        let mut write_err: Option<WriteRecordsError> = None;
        let summary = sim.stream(true_angle, &mut rng, |s| {
            if write_err.is_some() {
                return;
            }
            line.clear();
            if let Err(e) = push_sample_row(i, angle, spin_hz, &s, &mut line) {
                write_err = Some(WriteRecordsError::Row(e));
            } else if let Err(e) = w.write_all(line.as_bytes()) {
                write_err = Some(e.into());
            }
        })?;
        if let Some(e) = write_err {
            return Err(e);
        }
        records.push(RecordMeta::new(sim, i, angle, true_angle, &summary));
    }
    Ok(records)
}
