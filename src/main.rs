//! `magsonde`: the command-line workbench for simulating and calibrating
//! MAGSONDE spinning-body magnetometers.
//!
//! This binary is the only part of the workspace that touches files, the
//! terminal and exit codes. Exit codes: 0 success, 2 bad input (file, key,
//! argument), 1 runtime failure.

// The doc comments of the argument structs are clap's `--help` texts, written for a
// terminal: `bonferroni[:ALPHA]` and `<run-dir>` there are neither links nor HTML.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

mod cmd;
mod console;
mod error;
mod io;
mod plots;

use clap::{Parser, Subcommand};

use crate::error::CliError;

/// Workbench for simulating and calibrating MAGSONDE magnetometers.
#[derive(Debug, Parser)]
#[command(name = "magsonde", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate the records of a scenario and write records.csv and meta.json.
    Simulate(cmd::simulate::SimulateArgs),
    /// Calibrate a sensor from a reduced table or a time series CSV.
    Calibrate(cmd::calibrate::CalibrateArgs),
    /// Run the Monte Carlo study of a scenario: summary.json, summary.csv, figures.
    Run(cmd::run::RunArgs),
    /// Combine the shards of `magsonde run --shard K/N` into the single run's summary.
    Merge(cmd::merge::MergeArgs),
    /// Redraw the Monte Carlo figures of a run directory without rerunning it.
    Plot(cmd::plot::PlotArgs),
    /// The discrepancy study: reproduce ARL-MR-524, invert the observed ratio
    /// for each candidate explanation, simulate each one and the frequency
    /// experiment; writes DIR/report.md (what `magsonde` with no arguments runs).
    Study(cmd::study::StudyArgs),
    /// Experiment design: D-/A-optimal angle sets, predicted and Monte Carlo standard
    /// errors, curvature and Eq 4-vs-Eq 5 power, and the frequency plan (docs/design.md).
    Design(cmd::design::DesignArgs),
    /// Time the reference workload report-mc: the hand loop, the generator and
    /// the engine on 1 and all threads, against the targets (docs/performance.md).
    Bench(cmd::bench::BenchArgs),
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout with exit 0, usage errors
            // to stderr with exit 2.
            e.exit();
        }
    };
    let result = match cli.command {
        Some(Command::Simulate(args)) => cmd::simulate::run(&args),
        Some(Command::Calibrate(args)) => cmd::calibrate::run(&args),
        Some(Command::Run(args)) => cmd::run::run(&args),
        Some(Command::Merge(args)) => cmd::merge::run(&args),
        Some(Command::Plot(args)) => cmd::plot::run(&args),
        Some(Command::Study(args)) => cmd::study::run(&args),
        Some(Command::Design(args)) => cmd::design::run(&args),
        Some(Command::Bench(args)) => cmd::bench::run(&args),
        None => cmd::default_job(),
    };
    match result {
        Ok(()) | Err(CliError::Closed) => {}
        Err(err) => std::process::exit(report(&err)),
    }
}

/// Print an error chain to stderr and return the exit code for it.
fn report(err: &CliError) -> i32 {
    eprintln!("error: {err}");
    err.exit_code()
}
