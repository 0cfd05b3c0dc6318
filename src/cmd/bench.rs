//! `magsonde bench [--trials N] [--loop-trials N] [--repeat R] [--threads T] [--json]`:
//! time the reference workload "report-mc" on this machine, in one process.
//!
//! The workload is `scenarios/bench/report-mc.toml` (embedded). Measured, each
//! as the best of `--repeat` rounds (the rounds interleave the items, so a
//! burst of load on a shared machine hits them alike):
//!
//! - the reference hand loop (`magsonde_mc::bench`) in lock-step, the twelve
//!   records of a trial advancing together (`trial_lockstep`, the yardstick),
//!   and the serial loop one record at a time (`trial`, the yardstick of
//!   issue 8): ns per simulated sample (warm-up included) and trials/s;
//! - the generator alone: `Simulator::stream_outputs` one record at a time
//!   with the block kernel and with the general per-sample kernel forced
//!   (`with_general_kernel`, same output), and `stream_outputs_group` (what
//!   the engine calls: the twelve records of a trial through the lock-step
//!   kernel, same output): ns per simulated sample;
//! - the engine end to end (`engine::run_in_pool`, no observer) on 1 thread
//!   and on `--threads` threads (default: all cores): trials/s;
//! - the ratios against the targets of docs/performance.md: the lock-step
//!   loop ≥ 1.8 × the serial loop, the engine on one thread ≥ 1.0 × the
//!   lock-step loop's trials/s (and, for comparison, issue 8's engine ≥
//!   0.8 × the serial loop), all threads ≥ 1.9 × one thread
//!   (two cores), with PASS/FAIL; the peak resident memory (VmHWM) of the
//!   process and the load average before and after (Linux).
//!
//! The verdicts are reported, not enforced: the exit code is 0 unless the
//! benchmark itself fails.
//!
//! `magsonde bench recorded …` is the recorded-data benchmark instead
//! ([`super::bench_recorded`]): `calibrate` on a lab-size recording.

use anyhow::Context;
use magsonde_mc::bench::measure::{BenchPlan, measure};
use magsonde_mc::bench::results::BenchReport;
use magsonde_mc::scenario::Scenario;

use crate::error::{CliError, CliResult};

/// The embedded reference workload.
pub const REPORT_MC: &str = include_str!("../../scenarios/bench/report-mc.toml");

/// Arguments of `magsonde bench`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    /// Another benchmark instead of report-mc.
    #[command(subcommand)]
    pub mode: Option<BenchMode>,
    /// Engine trials per timed run.
    #[arg(long, default_value_t = 20_000)]
    pub trials: u64,
    /// Trials of the hand loop (and records of the generator) per timed run.
    #[arg(long, default_value_t = 4_000)]
    pub loop_trials: u64,
    /// Rounds; each figure is the best round.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
    /// Threads of the multi-threaded engine run [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the results as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The other benchmarks of `magsonde bench`.
#[derive(Debug, clap::Subcommand)]
pub enum BenchMode {
    /// Time `magsonde calibrate` on a lab-size recording (one CSV and a run sheet,
    /// 1 and 2 threads): MB/s and peak memory against the targets of issue 25.
    Recorded(super::bench_recorded::RecordedArgs),
}

/// A field of a `/proc` file (`key` empty: the whole file, trimmed).
pub(crate) fn proc_field(file: &str, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(file).ok()?;
    if key.is_empty() {
        return Some(text.trim().to_owned());
    }
    text.lines()
        .find_map(|l| l.strip_prefix(key))
        .map(|v| v.trim().to_owned())
}

/// The peak resident memory (VmHWM) of process `pid` in bytes (Linux).
pub(crate) fn vm_hwm(pid: u32) -> Option<u64> {
    let v = proc_field(&format!("/proc/{pid}/status"), "VmHWM:")?;
    let kb: u64 = v.trim_end_matches("kB").trim().parse().ok()?;
    Some(kb * 1024)
}

fn peak_rss_mib() -> Option<f64> {
    vm_hwm(std::process::id()).map(|b| b as f64 / f64::from(1u32 << 20))
}

/// CPU time of the whole process so far, in seconds: the sum over its
/// threads of the first field of `/proc/self/task/*/schedstat` (ns on CPU).
/// Unlike the wall clock it does not count time spent waiting for a core,
/// so on a loaded machine it still measures the work (Linux only).
fn process_cpu_s() -> Option<f64> {
    let mut total = 0u64;
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let path = entry.ok()?.path().join("schedstat");
        let text = std::fs::read_to_string(path).ok()?;
        total += text.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total as f64 * 1e-9)
}

/// Wall and CPU time of one timed item.
pub fn run(args: &BenchArgs) -> CliResult {
    if let Some(BenchMode::Recorded(r)) = &args.mode {
        return super::bench_recorded::run(r);
    }
    if args.trials == 0 || args.loop_trials == 0 || args.repeat == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "--trials, --loop-trials and --repeat must be at least 1"
        )));
    }
    if args.threads == Some(0) {
        return Err(CliError::input(anyhow::anyhow!(
            "--threads 0: expected a number of threads >= 1"
        )));
    }
    let mut sc = Scenario::parse("scenarios/bench/report-mc.toml", REPORT_MC)
        .context("the embedded report-mc scenario")
        .map_err(CliError::runtime)?;
    sc.override_monte_carlo(Some(args.trials), None)
        .map_err(CliError::runtime)?;
    let plan = BenchPlan {
        trials: args.trials,
        loop_trials: args.loop_trials,
        repeat: args.repeat,
        threads: args.threads,
    };
    let load_before = proc_field("/proc/loadavg", "");
    let mut times = measure(&sc, &plan, &process_cpu_s).map_err(CliError::runtime)?;
    times.load_average_before = load_before;
    times.load_average_after = proc_field("/proc/loadavg", "");
    times.peak_rss_mib = peak_rss_mib();
    let report = BenchReport::new(times);
    if args.json {
        let text = serde_json::to_string_pretty(&report)
            .context("cannot serialize the report")
            .map_err(CliError::runtime)?;
        println!("{text}");
    } else {
        print!("{}", magsonde_report::bench::text(&report));
    }
    Ok(())
}
