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
use magsonde_mc::engine::{self, EngineConfig, NoObserver, RunResult};
use magsonde_mc::scenario::Scenario;
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;
use serde::Serialize;

use crate::error::{CliError, CliResult};

/// The embedded reference workload.
pub const REPORT_MC: &str = include_str!("../../scenarios/bench/report-mc.toml");

/// Target: engine trials/s on one thread over the lock-step hand loop's.
pub const TARGET_ENGINE_OVER_LOOP: f64 = 1.0;
/// Target: the lock-step hand loop's trials/s over the serial loop's.
pub const TARGET_LOCKSTEP_OVER_SERIAL: f64 = 1.8;
/// The target of issue 8, kept for comparison: engine trials/s on one
/// thread over the serial hand loop's.
pub const TARGET_ENGINE_OVER_SERIAL: f64 = 0.8;
/// Target: engine trials/s on two threads over one thread.
pub const TARGET_SCALING_2T: f64 = 1.9;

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

/// Time per simulated sample (warm-up included), wall clock and process CPU.
#[derive(Debug, Serialize)]
struct Figure {
    wall_ns_per_sample: f64,
    /// `None` where per-thread CPU times are not available.
    cpu_ns_per_sample: Option<f64>,
}

/// One verdict.
#[derive(Debug, Serialize)]
struct Check {
    what: &'static str,
    value: f64,
    target: f64,
    pass: bool,
}

/// Everything `magsonde bench` reports.
#[derive(Debug, Serialize)]
struct BenchReport {
    workload: &'static str,
    samples_per_trial: usize,
    repeat: u32,
    threads: usize,
    load_average_before: Option<String>,
    load_average_after: Option<String>,
    reference_loop: Figure,
    reference_loop_trials_per_s: f64,
    reference_serial_loop: Figure,
    reference_serial_loop_trials_per_s: f64,
    generator_block_kernel: Figure,
    generator_lockstep_group: Figure,
    generator_general_kernel: Figure,
    engine_1_thread: Figure,
    engine_1_thread_trials_per_s: f64,
    engine_n_threads: Figure,
    engine_n_threads_trials_per_s: f64,
    engine_trials: u64,
    loop_trials: u64,
    ratio_mean_engine: Option<f64>,
    ratio_mean_loop: f64,
    peak_rss_mib: Option<f64>,
    checks: Vec<Check>,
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
    let lt = args.loop_trials as f64;
    let et = args.trials as f64;
    let samples_loop = lt * per_trial as f64;
    let samples_engine = et * per_trial as f64;
    let ns = |t: f64, samples: f64| t * 1e9 / samples;
    let fig = |t: (f64, f64), samples: f64| Figure {
        wall_ns_per_sample: ns(t.0, samples),
        cpu_ns_per_sample: t.1.is_finite().then(|| ns(t.1, samples)),
    };
    let loop_tps = lt / t_loop.0;
    let serial_tps = lt / t_serial.0;
    let (e1, en) = (et / t_1.0, et / t_n.0);
    // CPU-time form of the first ratio: immune to waiting for a core.
    let cpu_ratio =
        (t_loop.1.is_finite() && t_1.1.is_finite()).then(|| (t_loop.1 / lt) / (t_1.1 / et));
    let lockstep_cpu =
        (t_loop.1.is_finite() && t_serial.1.is_finite()).then(|| t_serial.1 / t_loop.1);
    let mut checks = vec![Check {
        what: "lock-step loop / serial loop (trials/s, wall)",
        value: loop_tps / serial_tps,
        target: TARGET_LOCKSTEP_OVER_SERIAL,
        pass: loop_tps / serial_tps >= TARGET_LOCKSTEP_OVER_SERIAL,
    }];
    if let Some(v) = lockstep_cpu {
        checks.push(Check {
            what: "lock-step loop / serial loop (trials per CPU-s)",
            value: v,
            target: TARGET_LOCKSTEP_OVER_SERIAL,
            pass: v >= TARGET_LOCKSTEP_OVER_SERIAL,
        });
    }
    checks.push(Check {
        what: "engine on 1 thread / lock-step loop (trials/s, wall)",
        value: e1 / loop_tps,
        target: TARGET_ENGINE_OVER_LOOP,
        pass: e1 / loop_tps >= TARGET_ENGINE_OVER_LOOP,
    });
    if let Some(v) = cpu_ratio {
        checks.push(Check {
            what: "engine on 1 thread / lock-step loop (trials per CPU-s)",
            value: v,
            target: TARGET_ENGINE_OVER_LOOP,
            pass: v >= TARGET_ENGINE_OVER_LOOP,
        });
    }
    if t_serial.1.is_finite() && t_1.1.is_finite() {
        let v = (t_serial.1 / lt) / (t_1.1 / et);
        checks.push(Check {
            what: "engine on 1 thread / serial loop (trials per CPU-s)",
            value: v,
            target: TARGET_ENGINE_OVER_SERIAL,
            pass: v >= TARGET_ENGINE_OVER_SERIAL,
        });
    }
    if threads == 2 {
        checks.push(Check {
            what: "engine on 2 threads / on 1 thread (trials/s, wall)",
            value: en / e1,
            target: TARGET_SCALING_2T,
            pass: en / e1 >= TARGET_SCALING_2T,
        });
    }
    let report = BenchReport {
        workload: "report-mc (scenarios/bench/report-mc.toml)",
        samples_per_trial: per_trial,
        repeat: args.repeat,
        threads,
        load_average_before: load_before,
        load_average_after: load_after,
        reference_loop: fig(t_loop, samples_loop),
        reference_loop_trials_per_s: loop_tps,
        reference_serial_loop: fig(t_serial, samples_loop),
        reference_serial_loop_trials_per_s: serial_tps,
        generator_block_kernel: fig(t_block, samples_loop),
        generator_lockstep_group: fig(t_group, samples_loop),
        generator_general_kernel: fig(t_general, samples_loop),
        engine_1_thread: fig(t_1, samples_engine),
        engine_1_thread_trials_per_s: e1,
        engine_n_threads: fig(t_n, samples_engine),
        engine_n_threads_trials_per_s: en,
        engine_trials: args.trials,
        loop_trials: args.loop_trials,
        ratio_mean_engine: ratio_engine,
        ratio_mean_loop: ratio_loop,
        peak_rss_mib: peak_rss_mib(),
        checks,
    };
    if args.json {
        let text = serde_json::to_string_pretty(&report)
            .context("cannot serialize the report")
            .map_err(CliError::runtime)?;
        println!("{text}");
    } else {
        print!("{}", format_report(&report));
    }
    Ok(())
}

fn format_report(r: &BenchReport) -> String {
    let mut s = String::new();
    let mut line = |t: String| {
        s.push_str(&t);
        s.push('\n');
    };
    line(format!(
        "magsonde bench: {}, {} simulated samples per trial, best of {}",
        r.workload, r.samples_per_trial, r.repeat
    ));
    if let Some(l) = &r.load_average_before {
        line(format!(
            "load average before: {l}; after: {}",
            r.load_average_after.as_deref().unwrap_or("?")
        ));
    }
    line(String::new());
    line(format!(
        "{:<32} {:>10} {:>10} {:>12}",
        "ns per simulated sample", "wall", "CPU", "trials/s"
    ));
    let cpu = |f: &Figure| {
        f.cpu_ns_per_sample
            .map_or_else(|| "-".to_owned(), |v| format!("{v:.3}"))
    };
    let rows: [(String, &Figure, Option<f64>); 7] = [
        (
            "reference hand loop, lock-step".to_owned(),
            &r.reference_loop,
            Some(r.reference_loop_trials_per_s),
        ),
        (
            "reference hand loop, serial".to_owned(),
            &r.reference_serial_loop,
            Some(r.reference_serial_loop_trials_per_s),
        ),
        (
            "generator, block kernel".to_owned(),
            &r.generator_block_kernel,
            None,
        ),
        (
            "generator, lock-step group".to_owned(),
            &r.generator_lockstep_group,
            None,
        ),
        (
            "generator, general kernel".to_owned(),
            &r.generator_general_kernel,
            None,
        ),
        (
            "engine, 1 thread".to_owned(),
            &r.engine_1_thread,
            Some(r.engine_1_thread_trials_per_s),
        ),
        (
            format!("engine, {} threads", r.threads),
            &r.engine_n_threads,
            Some(r.engine_n_threads_trials_per_s),
        ),
    ];
    for (name, f, tps) in rows {
        line(format!(
            "{name:<32} {:>10.3} {:>10} {:>12}",
            f.wall_ns_per_sample,
            cpu(f),
            tps.map_or_else(String::new, |v| format!("{v:.0}"))
        ));
    }
    line(format!(
        "(hand loop and generator: {} trials; engine: {} trials; the general kernel gives the same output; \
         CPU of the {}-thread engine is the sum over threads)",
        r.loop_trials, r.engine_trials, r.threads
    ));
    line(String::new());
    for c in &r.checks {
        line(format!(
            "{:<56} {:>6.3}  (target >= {:.2})  {}",
            c.what,
            c.value,
            c.target,
            if c.pass { "PASS" } else { "FAIL" }
        ));
    }
    line(format!(
        "mean ratio Sf_p2p/Sf_avg: engine {}, loop {:.5}",
        r.ratio_mean_engine
            .map_or_else(|| "-".to_owned(), |v| format!("{v:.5}")),
        r.ratio_mean_loop
    ));
    if let Some(m) = r.peak_rss_mib {
        line(format!("peak resident memory (VmHWM): {m:.1} MiB"));
    }
    s
}
