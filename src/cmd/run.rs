//! `magsonde run <scenario.toml> [--out DIR] [--trials N] [--seed S] [--threads T] [--quiet]
//! [--format png|svg] [--no-plots] [--shard K/N]` and `magsonde run --resume DIR`: the Monte
//! Carlo study of a scenario ([`magsonde_workflow::run`], which documents the outputs,
//! the checkpoints and the shards).
//!
//! The scenario is read, validated and checked against the work limits
//! (`magsonde_mc::budget`, unless `--force`) before anything is written
//! ([`magsonde_workflow::run::prepare`]). A
//! short table goes to stdout; a progress bar with ETA to stderr when it is
//! a terminal (off with `--quiet`).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use magsonde_mc::engine::{self, RunResult, Shard};
use magsonde_mc::scenario::Scenario;
use magsonde_workflow::run::{
    self as workflow, ResumeSettings, RunOverrides, RunSettings, Workers,
};
use magsonde_workflow::{Error, Store};

use crate::console::{self, Console, ConsoleConfig};
use crate::error::{CliError, CliResult};
use crate::io::Disk;
use crate::plots::FigureFormat;

/// Arguments of `magsonde run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The scenario file (TOML); see docs/scenarios.md. Not with --resume.
    #[arg(required_unless_present = "resume")]
    pub scenario: Option<PathBuf>,
    /// Output directory [default: out/<scenario name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the number of trials (fixed-count runs).
    #[arg(long)]
    pub trials: Option<u64>,
    /// Override the master seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Format of the figures in DIR/figures/: histograms of Sf_avg, Sf_amp and
    /// the ratio for each of the first 8 sweep points and each estimator
    /// (first 100000 trials each), and the sweep figures (docs/plots.md).
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// Write no figures (and no figures/histograms.json).
    #[arg(long)]
    pub no_plots: bool,
    /// Run even when the estimated work exceeds the limit of
    /// `magsonde_mc::budget::MAX_SIMULATED_SAMPLES` (10^12 simulated samples).
    #[arg(long)]
    pub force: bool,
    /// Continue the interrupted run in DIR from DIR/checkpoint.json (same
    /// scenario, seed, figure settings; any --threads). Ends with the same
    /// files, byte for byte, as an uninterrupted run. Fixed-count runs only.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["scenario", "out", "trials", "seed", "format", "no_plots", "force", "shard"]
    )]
    pub resume: Option<PathBuf>,
    /// Run only shard K of N (0 <= K < N): the chunks of 500 trials whose index
    /// is K mod N at every sweep point. Writes DIR/shard.json and no summary;
    /// combine the N shards with `magsonde merge`. Fixed-count runs only.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse::<Shard>().map_err(|e| match e {
        engine::EngineError::Config(m) => m,
        other => other.to_string(),
    })
}

/// The stdout report of a finished run (or merge).
pub fn print_report(result: &RunResult, out: &Path) -> CliResult {
    let report = magsonde_report::run::terminal_report(result);
    console::out(format_args!("{report}wrote {}\n", out.display()))
}

/// Run `magsonde run`.
pub fn run(args: &RunArgs) -> CliResult {
    let console = Console::new(ConsoleConfig {
        chatty: !args.quiet,
    });
    if let Some(dir) = &args.resume {
        let how = ResumeSettings {
            workers: Workers::Threads(args.threads),
            progress: !args.quiet,
        };
        let outcome = workflow::resume(&Disk, &console, dir, &how)?;
        return print_report(&outcome.result, dir);
    }
    let Some(scenario) = &args.scenario else {
        return Err(CliError::input(anyhow!(
            "expected a scenario file or --resume DIR"
        )));
    };
    let file = scenario.display().to_string();
    let text = Disk.read_text(scenario)?;
    let overrides = RunOverrides {
        trials: args.trials,
        seed: args.seed,
        sharded: args.shard.is_some(),
        force: args.force,
    };
    let parse = || Scenario::parse(&file, &text).map_err(Error::input);
    let sc = workflow::prepare(&console, &file, parse, &overrides)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    let settings = RunSettings {
        workers: Workers::Threads(args.threads),
        progress: !args.quiet,
        figures: (!args.no_plots).then_some(args.format.into()),
        distributions: true,
    };
    if let Some(shard) = args.shard {
        let done = workflow::run_shard(&Disk, &console, &sc, shard, &out, &settings)?;
        return console::out(format_args!(
            "shard {shard}: {} chunks, {} trials over {} sweep points\nwrote {}\n",
            done.chunks,
            done.trials,
            done.points,
            done.file.display()
        ));
    }
    let outcome = workflow::run_scenario(&Disk, &console, &sc, &out, &settings)?;
    print_report(&outcome.result, &out)
}
