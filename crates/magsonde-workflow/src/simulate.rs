//! `magsonde simulate`: the records of a scenario, every stage of the
//! signal chain, into records.csv and meta.json, and a figure of each of the
//! first records.
//!
//! Outputs, in the output directory:
//! - `records.csv`: one row per kept sample, with the columns of
//!   [`magsonde_mc::files::simulate::RECORD_COLUMNS`];
//! - `meta.json`: the scenario as resolved (every default filled in), the
//!   validated sensor and record models, the seed and trial, per-record truth
//!   (ideal and filtered DC level and amplitude, filter gain and phase at the
//!   spin frequency, clipped-sample count) and the program version. Each
//!   record has its nominal `angle_deg` (the `angle_deg` of records.csv, what
//!   a calibration uses) and the `true_angle_deg` = nominal +
//!   `experiment.angle_offset_deg` it was simulated at (and its truth is for).
//!
//! With figures, also the time-series figure of each of the first
//! [`MAX_RECORD_FIGURES`] records, `record-{i:03}.png` (or `.svg`), `i` the
//! 0-based record number of `records.csv`: the ideal, filtered, noisy and
//! quantized output over the first three spin cycles with the record's
//! reductions ([`magsonde_report::figures::record_figure`]). The figure's data
//! are the written data: each record is simulated again from its
//! [`record_key`] stream, which `Simulator::simulate_record` consumes exactly
//! as the writer does.

use std::path::PathBuf;

use magsonde_mc::budget::check_simulate;
use magsonde_mc::files::simulate::{SimulateMeta, record_key, write_records};
use magsonde_mc::scenario::Scenario;
use magsonde_report::figures::{RecordFigureConfig, record_figure};
use magsonde_sim::sim::{Record, Simulator};

use crate::VERSION;
use crate::calibrate::PlotsConfig;
use crate::error::{Error, Result};
use crate::figures::Album;
use crate::monitor::Monitor;
use crate::store::Store;

/// Records with a figure (the first ones).
pub const MAX_RECORD_FIGURES: usize = 12;

/// A simulation to run.
#[derive(Debug, Clone)]
pub struct SimulateJob {
    /// The scenario, validated.
    pub scenario: Scenario,
    /// Its file's name, for messages and meta.json.
    pub file: String,
    /// Output directory.
    pub out: PathBuf,
    /// The master seed; `None`: the scenario's.
    pub seed: Option<u64>,
    /// Which Monte Carlo trial's records (each trial has its own streams).
    pub trial: u64,
    /// Record figures.
    pub plots: Option<PlotsConfig>,
    /// Simulate even when the work or records.csv exceeds the limits of
    /// [`magsonde_mc::budget::check_simulate`] (the CLI's `--force`).
    pub force: bool,
}

/// Simulate `job`'s records and write them, unless the work or records.csv
/// would exceed the limits and `job.force` is not set.
///
/// # Errors
/// Bad input for a sensor and experiment that cannot be simulated or for work
/// over the limits (naming the option that forces it); runtime errors for
/// simulation, drawing and storage failures.
pub fn simulate(store: &dyn Store, monitor: &dyn Monitor, job: &SimulateJob) -> Result {
    let (scenario, file, out) = (&job.scenario, job.file.as_str(), &job.out);
    if !job.force {
        check_simulate(file, scenario)
            .map_err(|e| Error::input_message(crate::run::budget_message(&e)))?;
    }
    for w in &scenario.warnings {
        monitor.warning(&format!("{file}: {w}").into());
    }
    let seed = job.seed.unwrap_or(scenario.monte_carlo.seed);
    let sim = Simulator::new(scenario.sensor.clone(), scenario.experiment.record.clone()).map_err(
        |e| {
            Error::input_from(
                format!("{file}: the sensor and experiment cannot be simulated"),
                e,
            )
        },
    )?;
    let angles = scenario.experiment.record_angles();
    store.ensure_dir(out)?;
    let mut records = Vec::new();
    store.write_atomic(&out.join("records.csv"), &mut |w| {
        records =
            write_records(scenario, &sim, seed, job.trial, w).map_err(std::io::Error::other)?;
        Ok(())
    })?;
    let meta = SimulateMeta::new(VERSION, scenario, file, &sim, seed, job.trial, records);
    store.write_atomic(&out.join("meta.json"), &mut |w| {
        serde_json::to_writer_pretty(&mut *w, &meta)?;
        writeln!(w)
    })?;
    monitor.note(&format!(
        "wrote {} records ({} samples each) to {}",
        angles.len(),
        sim.kept_samples(),
        out.display()
    ));
    if let Some(plots) = &job.plots {
        record_figures(store, monitor, job, &sim, seed, plots)?;
    }
    Ok(())
}

/// Record `i` (at nominal angle `angle`) of trial `trial` with every stage
/// of the signal chain: the samples records.csv holds for it (the same key,
/// the same stream).
///
/// # Errors
/// A runtime error naming the record when the simulation fails.
pub fn simulated_record(
    scenario: &Scenario,
    sim: &Simulator,
    (seed, trial): (u64, u64),
    i: usize,
    angle: f64,
) -> Result<Record> {
    let mut rng = record_key(seed, trial, i).rng();
    sim.simulate_record(scenario.experiment.true_angle_deg(angle), &mut rng)
        .map_err(|e| Error::runtime_from(format!("record {i}: the simulation failed"), e))
}

/// Every record of `job` in memory (the Python package's arrays), each with
/// its nominal angle, and meta.json's text: what [`simulate`] writes, less
/// records.csv's text. Nothing is written and no figure drawn.
///
/// # Errors
/// As [`simulate`].
pub fn simulate_records(monitor: &dyn Monitor, job: &SimulateJob) -> Result<SimulatedRecords> {
    let store = crate::MemoryStore::new();
    let quiet = SimulateJob {
        plots: None,
        ..job.clone()
    };
    simulate(&store, monitor, &quiet)?;
    let meta = store.read_text(&job.out.join("meta.json"))?;
    let scenario = &job.scenario;
    let seed = job.seed.unwrap_or(scenario.monte_carlo.seed);
    let sim = Simulator::new(scenario.sensor.clone(), scenario.experiment.record.clone())
        .map_err(|e| Error::input_from(format!("{}: cannot be simulated", job.file), e))?;
    let records = scenario
        .experiment
        .record_angles()
        .iter()
        .enumerate()
        .map(|(i, &angle)| {
            simulated_record(scenario, &sim, (seed, job.trial), i, angle).map(|r| (angle, r))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(SimulatedRecords { records, meta })
}

/// The records of a simulation in memory ([`simulate_records`]).
#[derive(Debug, Clone)]
pub struct SimulatedRecords {
    /// Each record's nominal angle (degrees, records.csv's `angle_deg`) and
    /// its samples at every stage.
    pub records: Vec<(f64, Record)>,
    /// meta.json's text.
    pub meta: String,
}

/// The figures of the first [`MAX_RECORD_FIGURES`] records.
fn record_figures(
    store: &dyn Store,
    monitor: &dyn Monitor,
    job: &SimulateJob,
    sim: &Simulator,
    seed: u64,
    plots: &PlotsConfig,
) -> Result {
    let (scenario, trial) = (&job.scenario, job.trial);
    let cfg = RecordFigureConfig {
        format: plots.format,
        quantized: scenario.sensor.adc.is_some(),
        ..RecordFigureConfig::default()
    };
    let angles = scenario.experiment.record_angles();
    let shown = angles.len().min(MAX_RECORD_FIGURES);
    let mut album = Album::new();
    for (i, &angle) in angles.iter().enumerate().take(shown) {
        let record = simulated_record(scenario, sim, (seed, trial), i, angle)?;
        let label = format!(
            "scenario {} (seed {seed}, trial {trial}), record {i}",
            scenario.name
        );
        let stem = format!("record-{i:03}");
        album.render_into(store, &plots.dir, || {
            Ok(vec![record_figure(&record, &label, &stem, &cfg)?])
        })?;
    }
    let more = if angles.len() > shown {
        format!(" (the first {shown} of {} records)", angles.len())
    } else {
        String::new()
    };
    monitor.note(&format!(
        "wrote {shown} record figures{more} to {}",
        plots.dir.display()
    ));
    Ok(())
}
