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

use std::hint::black_box;
use std::time::Instant;

use anyhow::Context;
use magsonde_mc::bench::ReferenceWorkload;
use magsonde_mc::bench::results::{BenchReport, BenchTimes};
use magsonde_mc::engine::{self, EngineConfig, NoObserver, RunResult};
use magsonde_mc::scenario::Scenario;
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;

use crate::error::{CliError, CliResult};

/// The embedded reference workload.
pub const REPORT_MC: &str = include_str!("../../scenarios/bench/report-mc.toml");

/// Arguments of `magsonde bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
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

fn proc_field(file: &str, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(file).ok()?;
    if key.is_empty() {
        return Some(text.trim().to_owned());
    }
    text.lines()
        .find_map(|l| l.strip_prefix(key))
        .map(|v| v.trim().to_owned())
}

fn peak_rss_mib() -> Option<f64> {
    let v = proc_field("/proc/self/status", "VmHWM:")?;
    let kb: f64 = v.trim_end_matches("kB").trim().parse().ok()?;
    Some(kb / 1024.0)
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
struct Timer {
    wall: Instant,
    cpu: Option<f64>,
}

impl Timer {
    fn start() -> Self {
        Timer {
            cpu: process_cpu_s(),
            wall: Instant::now(),
        }
    }

    /// Keeps the best (smallest) wall and CPU times in `slot`.
    fn stop(self, slot: &mut (f64, f64)) {
        let wall = self.wall.elapsed().as_secs_f64();
        let cpu = match (self.cpu, process_cpu_s()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        slot.0 = slot.0.min(wall);
        // f64::min ignores a NaN.
        slot.1 = slot.1.min(cpu);
    }
}

/// Run `magsonde bench`.
pub fn run(args: &BenchArgs) -> CliResult {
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
    let points = sc.points().map_err(CliError::runtime)?;
    let pool = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("cannot start the worker threads")
            .map_err(CliError::runtime)
    };
    let pool_1 = pool(1)?;
    let pool_n = pool(args.threads.unwrap_or(0))?;
    let threads = pool_n.current_num_threads();
    let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone())
        .map_err(CliError::runtime)?;
    let general = sim.clone().with_general_kernel();
    let reference = ReferenceWorkload::report_mc();
    let per_trial = reference.samples_per_trial();
    let angles = sc.experiment.record_angles();
    let cfg = EngineConfig::default();
    let load_before = proc_field("/proc/loadavg", "");

    let inf = (f64::INFINITY, f64::INFINITY);
    let (mut t_loop, mut t_block, mut t_general, mut t_1, mut t_n) = (inf, inf, inf, inf, inf);
    let mut t_serial = inf;
    let mut t_group = inf;
    let mut ratio_loop = 0.0;
    let mut last: Option<RunResult> = None;
    for _ in 0..args.repeat {
        let t = Timer::start();
        let mut sum = 0.0;
        for i in 0..args.loop_trials {
            sum += black_box(reference.trial_lockstep(sc.monte_carlo.seed, i)).ratio;
        }
        t.stop(&mut t_loop);
        ratio_loop = sum / args.loop_trials as f64;

        let t = Timer::start();
        let mut sum = 0.0;
        for i in 0..args.loop_trials {
            sum += black_box(reference.trial(sc.monte_carlo.seed, i)).ratio;
        }
        t.stop(&mut t_serial);
        black_box(sum);

        for (slot, s) in [(&mut t_block, &sim), (&mut t_general, &general)] {
            let t = Timer::start();
            let mut acc = 0.0;
            for i in 0..args.loop_trials {
                for (r, &angle) in angles.iter().enumerate() {
                    let mut rng = RecordKey::new(1, 0, i, r as u64).rng();
                    s.stream_outputs(angle, &mut rng, |out| acc += out.iter().sum::<f64>())
                        .map_err(CliError::runtime)?;
                }
            }
            black_box(acc);
            t.stop(slot);
        }

        let t = Timer::start();
        let mut acc = 0.0;
        let mut rngs = Vec::with_capacity(angles.len());
        for i in 0..args.loop_trials {
            rngs.clear();
            rngs.extend((0..angles.len()).map(|r| RecordKey::new(1, 0, i, r as u64).rng()));
            sim.stream_outputs_group(&angles, &mut rngs, |_, out| acc += out.iter().sum::<f64>())
                .map_err(CliError::runtime)?;
        }
        black_box(acc);
        t.stop(&mut t_group);

        for (slot, p) in [(&mut t_1, &pool_1), (&mut t_n, &pool_n)] {
            let t = Timer::start();
            let res = engine::run_in_pool(p, &points, &cfg, &mut NoObserver)
                .map_err(CliError::runtime)?;
            t.stop(slot);
            last = Some(res);
        }
    }
    let load_after = proc_field("/proc/loadavg", "");
    let ratio_engine = last.as_ref().and_then(|r| {
        r.points[0]
            .rows
            .iter()
            .find(|row| row.quantity == "ratio")
            .and_then(|row| row.mean)
    });
    let report = BenchReport::new(BenchTimes {
        workload: "report-mc (scenarios/bench/report-mc.toml)",
        samples_per_trial: per_trial,
        repeat: args.repeat,
        threads,
        engine_trials: args.trials,
        loop_trials: args.loop_trials,
        lockstep_loop: t_loop,
        serial_loop: t_serial,
        block_kernel: t_block,
        general_kernel: t_general,
        lockstep_group: t_group,
        engine_1: t_1,
        engine_n: t_n,
        ratio_mean_engine: ratio_engine,
        ratio_mean_loop: ratio_loop,
        load_average_before: load_before,
        load_average_after: load_after,
        peak_rss_mib: peak_rss_mib(),
    });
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
