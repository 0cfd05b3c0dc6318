//! `magsonde bench [--trials N] [--loop-trials N] [--repeat R] [--threads T] [--json]`:
//! time the reference workload "report-mc" on this machine, in one process.
//!
//! The workload is `scenarios/bench/report-mc.toml`, embedded and timed by
//! `magsonde_workflow::bench::report_mc` with this binary's `/proc` probe
//! ([`Proc`]). Measured, each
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

use magsonde_mc::bench::measure::BenchPlan;
use magsonde_workflow::bench::{Probe, report_mc};

use crate::console::print_json_or;
use crate::error::CliResult;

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
fn proc_field(file: &str, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(file).ok()?;
    if key.is_empty() {
        return Some(text.trim().to_owned());
    }
    text.lines()
        .find_map(|l| l.strip_prefix(key))
        .map(|v| v.trim().to_owned())
}

/// The benchmarks' probe: Linux's `/proc` (no figures elsewhere).
pub struct Proc;

impl Probe for Proc {
    /// VmHWM of `/proc/<pid>/status`.
    fn peak_rss_bytes(&self, pid: u32) -> Option<u64> {
        let v = proc_field(&format!("/proc/{pid}/status"), "VmHWM:")?;
        let kb: u64 = v.trim_end_matches("kB").trim().parse().ok()?;
        Some(kb * 1024)
    }

    /// `/proc/loadavg`.
    fn load_average(&self) -> Option<String> {
        proc_field("/proc/loadavg", "")
    }

    /// The sum over the process's threads of the first field of
    /// `/proc/self/task/*/schedstat` (ns on CPU).
    fn cpu_s(&self) -> Option<f64> {
        let mut total = 0u64;
        for entry in std::fs::read_dir("/proc/self/task").ok()? {
            let path = entry.ok()?.path().join("schedstat");
            let text = std::fs::read_to_string(path).ok()?;
            total += text.split_whitespace().next()?.parse::<u64>().ok()?;
        }
        Some(total as f64 * 1e-9)
    }
}

/// Run `magsonde bench`.
pub fn run(args: &BenchArgs) -> CliResult {
    if let Some(BenchMode::Recorded(r)) = &args.mode {
        return super::bench_recorded::run(r);
    }
    let plan = BenchPlan {
        trials: args.trials,
        loop_trials: args.loop_trials,
        repeat: args.repeat,
        threads: args.threads,
    };
    let report = report_mc(&Proc, &plan)?;
    print_json_or(args.json, &report, &magsonde_report::bench::text(&report))
}
