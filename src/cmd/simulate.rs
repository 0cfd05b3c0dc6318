//! `magsonde simulate <scenario.toml> [--out DIR] [--plots DIR [--format png|svg]]`:
//! simulate the records of a scenario and write every stage of the signal chain
//! ([`magsonde_workflow::simulate`] documents the outputs).

use std::path::{Path, PathBuf};

use magsonde_workflow::calibrate::PlotsConfig;
use magsonde_workflow::run::read_scenario;
use magsonde_workflow::simulate::{SimulateJob, simulate};

use crate::console::{Console, ConsoleConfig};
use crate::error::CliResult;
use crate::io::Disk;
use crate::plots::FigureFormat;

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

/// Run `magsonde simulate`.
pub fn run(args: &SimulateArgs) -> CliResult {
    let (file, scenario) = read_scenario(&Disk, &args.scenario)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(&scenario.name));
    let job = SimulateJob {
        scenario,
        file,
        out,
        seed: args.seed,
        trial: args.trial,
        plots: args.plots.clone().map(|dir| PlotsConfig {
            dir,
            format: args.format.into(),
        }),
        force: args.force,
    };
    let console = Console::new(ConsoleConfig { chatty: true });
    Ok(simulate(&Disk, &console, &job)?)
}
