//! `magsonde bench recorded [--mb 300] [--dir DIR] [--repeat R] [--json]`: time
//! `magsonde calibrate` on a lab-size recording (issue 25, docs/performance.md).
//!
//! The work is `magsonde_workflow::bench_recorded::run`: the recording is
//! written into DIR (`recording.csv`, `runs/runs.csv` with one data file per
//! record, and the stamp `recording.json`) unless DIR holds it already for
//! the same arguments and program version (`--rewrite` writes it again).
//! Each case then runs this executable as a child process
//! (`magsonde_workflow::bench_recorded::child`); its wall time is measured
//! from the start to its exit, and its peak resident memory is the largest
//! VmHWM of `/proc/<pid>/status` ([`super::bench::Proc`]) read every 5 ms
//! while it runs (VmHWM is a high-water mark, so the last read before the
//! exit misses at most what the child allocates in its last 5 ms; no figure
//! off Linux).
//!
//! The verdicts are reported, not enforced: the exit code is 0 unless the
//! benchmark itself fails.

use std::path::PathBuf;

use anyhow::Context;
use magsonde_workflow::bench_recorded::measure::text;
use magsonde_workflow::bench_recorded::{RecordedBenchJob, RecordingConfig};

use super::bench::Proc;
use crate::console::{Console, ConsoleConfig, print_json_or};
use crate::error::{CliError, CliResult};
use crate::io::Disk;

/// Arguments of `magsonde bench recorded`.
#[derive(Debug, clap::Args)]
pub struct RecordedArgs {
    /// Size of recording.csv (megabytes, 10^6 bytes).
    #[arg(long, default_value_t = 300.0)]
    pub mb: f64,
    /// Folder of the recording (written if absent).
    #[arg(long, default_value = "out/bench-recorded")]
    pub dir: PathBuf,
    /// Rounds; each wall time is the best round.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
    /// Write the recording again even if DIR holds it.
    #[arg(long)]
    pub rewrite: bool,
    /// Sample rate of the records (Hz) [default: the scenario's 10 kHz]; lower for a quick check.
    #[arg(long)]
    pub sample_rate_hz: Option<f64>,
    /// Master seed [default: the scenario's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print the results as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Run `magsonde bench recorded`.
pub fn run(args: &RecordedArgs) -> CliResult {
    if !(args.mb.is_finite() && args.mb > 0.0) {
        return Err(CliError::input(anyhow::anyhow!(
            "--mb {}: expected a size in megabytes above 0, such as --mb 300",
            args.mb
        )));
    }
    let job = RecordedBenchJob {
        dir: args.dir.clone(),
        recording: RecordingConfig {
            target_bytes: (args.mb * 1e6).round() as u64,
            sample_rate_hz: args.sample_rate_hz,
            seed: args.seed,
        },
        rewrite: args.rewrite,
        repeat: args.repeat,
        exe: std::env::current_exe()
            .context("cannot find this executable to run calibrate")
            .map_err(CliError::runtime)?,
    };
    let console = Console::new(ConsoleConfig { chatty: true });
    let report = magsonde_workflow::bench_recorded::run(&Disk, &console, &Proc, &job)?;
    print_json_or(args.json, &report, &text(&report))
}
