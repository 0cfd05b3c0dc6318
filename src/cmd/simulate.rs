//! `magsonde simulate <scenario.toml> [--out DIR] [--plots DIR [--format png|svg]]`:
//! simulate the records of a scenario and write every stage of the signal chain.
//!
//! Outputs, in `DIR` (default `out/<scenario name>`):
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
//! With `--plots DIR`, also the time-series figure of each of the first
//! [`MAX_RECORD_FIGURES`] records, `DIR/record-{i:03}.png` (or `.svg`), `i` the
//! 0-based record number of `records.csv`: the ideal, filtered, noisy and
//! quantized output over the first three spin cycles with the record's
//! reductions (see [`magsonde_report::figures::record_figure`]). The figure's data are
//! the written data: each record is simulated again with the same
//! [`RecordKey`] stream, which `Simulator::simulate_record` consumes exactly as
//! `Simulator::stream` does.

use std::path::{Path, PathBuf};

use anyhow::Context;
use magsonde_mc::budget::check_simulate;
use magsonde_mc::files::simulate::{SimulateMeta, write_records};
use magsonde_mc::scenario::Scenario;
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;

use crate::error::{CliError, CliResult};
use crate::io::{self, Disk};
use crate::plots::FigureFormat;
use magsonde_report::figures::{RecordFigureConfig, record_figure};
use magsonde_workflow::figures::Album;

/// Records with a figure under `--plots` (the first ones).
pub const MAX_RECORD_FIGURES: usize = 12;

/// Arguments of `magsonde simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The scenario file (TOML); see docs/scenarios.md.
    pub scenario: PathBuf,
    /// Output directory [default: out/<scenario name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the scenario's master seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Which Monte Carlo trial's records to simulate (each trial has its own
    /// random streams).
    #[arg(long, default_value_t = 0)]
    pub trial: u64,
    /// Also write a time-series figure of each of the first 12 records into
    /// this directory (record-000.png, ...): ideal, filtered, noisy and
    /// quantized output over 3 spin cycles with max, min, mean and sine fit.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Figure format for --plots.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png, requires = "plots")]
    pub format: FigureFormat,
    /// Simulate even when the estimated work exceeds 10^12 samples or
    /// records.csv would exceed 10^10 bytes (see `crate::budget`).
    #[arg(long)]
    pub force: bool,
}

/// Where and how to write the record figures.
#[derive(Debug, Clone)]
struct PlotRequest {
    dir: PathBuf,
    format: FigureFormat,
}

/// Run `magsonde simulate`.
pub fn run(args: &SimulateArgs) -> CliResult {
    let text = io::read_text(&args.scenario)?;
    let file = args.scenario.display().to_string();
    let scenario = Scenario::parse(&file, &text).map_err(CliError::input)?;
    if !args.force {
        check_simulate(&file, &scenario).map_err(CliError::input)?;
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(&scenario.name));
    let plots = args.plots.clone().map(|dir| PlotRequest {
        dir,
        format: args.format,
    });
    simulate(
        &scenario,
        &file,
        &out,
        args.seed,
        args.trial,
        plots.as_ref(),
    )
}

fn simulate(
    scenario: &Scenario,
    file: &str,
    out: &Path,
    seed: Option<u64>,
    trial: u64,
    plots: Option<&PlotRequest>,
) -> CliResult {
    for w in &scenario.warnings {
        eprintln!("warning: {file}: {w}");
    }
    let seed = seed.unwrap_or(scenario.monte_carlo.seed);
    let sim = Simulator::new(scenario.sensor.clone(), scenario.experiment.record.clone())
        .with_context(|| format!("{file}: the sensor and experiment cannot be simulated"))
        .map_err(CliError::input)?;
    let angles = scenario.experiment.record_angles();
    io::ensure_dir(out)?;
    let mut records = Vec::new();
    io::write_atomic(&out.join("records.csv"), &mut |w| {
        records = write_records(scenario, &sim, seed, trial, w).map_err(std::io::Error::other)?;
        Ok(())
    })?;

    let meta = SimulateMeta::new(
        env!("CARGO_PKG_VERSION"),
        scenario,
        file,
        &sim,
        seed,
        trial,
        records,
    );
    io::write_atomic(&out.join("meta.json"), &mut |w| {
        serde_json::to_writer_pretty(&mut *w, &meta)?;
        writeln!(w)
    })?;
    eprintln!(
        "wrote {} records ({} samples each) to {}",
        angles.len(),
        sim.kept_samples(),
        out.display()
    );
    if let Some(req) = plots {
        let cfg = RecordFigureConfig {
            format: req.format.into(),
            quantized: scenario.sensor.adc.is_some(),
            ..RecordFigureConfig::default()
        };
        let shown = angles.len().min(MAX_RECORD_FIGURES);
        for (i, &angle) in angles.iter().enumerate().take(shown) {
            // Same key, same stream: exactly the samples written above.
            let mut rng = RecordKey::new(seed, 0, trial, i as u64).rng();
            let record = sim
                .simulate_record(scenario.experiment.true_angle_deg(angle), &mut rng)
                .with_context(|| format!("record {i}: simulation for the figure failed"))
                .map_err(CliError::runtime)?;
            let label = format!(
                "scenario {} (seed {seed}, trial {trial}), record {i}",
                scenario.name
            );
            let stem = format!("record-{i:03}");
            Album::new().render_into(&Disk, &req.dir, || {
                Ok(vec![record_figure(&record, &label, &stem, &cfg)?])
            })?;
        }
        let more = if angles.len() > shown {
            format!(" (the first {shown} of {} records)", angles.len())
        } else {
            String::new()
        };
        eprintln!(
            "wrote {shown} record figures{more} to {}",
            req.dir.display()
        );
    }
    Ok(())
}
