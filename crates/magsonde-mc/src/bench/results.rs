//! The results of `magsonde bench`: the best times of the timed items
//! ([`BenchTimes`], measured by the binary) turned into ns per simulated
//! sample, trials/s and the verdicts against the targets of
//! docs/performance.md ([`BenchReport::new`]). magsonde-report renders it.

use serde::Serialize;

/// Target: engine trials/s on one thread over the lock-step hand loop's.
pub const TARGET_ENGINE_OVER_LOOP: f64 = 1.0;
/// Target: the lock-step hand loop's trials/s over the serial loop's.
pub const TARGET_LOCKSTEP_OVER_SERIAL: f64 = 1.8;
/// The target of issue 8, kept for comparison: engine trials/s on one
/// thread over the serial hand loop's.
pub const TARGET_ENGINE_OVER_SERIAL: f64 = 0.8;
/// Target: engine trials/s on two threads over one thread.
pub const TARGET_SCALING_2T: f64 = 1.9;

/// The best (wall, CPU) seconds of one timed item; the CPU time is NaN
/// where per-thread CPU times are not available.
pub type BestTime = (f64, f64);

/// What the binary measured.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchTimes {
    /// The workload's name.
    pub workload: &'static str,
    /// Simulated samples per trial.
    pub samples_per_trial: usize,
    /// Rounds.
    pub repeat: u32,
    /// Threads of the multi-threaded engine run.
    pub threads: usize,
    /// Engine trials per timed run.
    pub engine_trials: u64,
    /// Trials of the hand loop (and records of the generator) per timed run.
    pub loop_trials: u64,
    /// The lock-step hand loop.
    pub lockstep_loop: BestTime,
    /// The serial hand loop.
    pub serial_loop: BestTime,
    /// The generator, block kernel.
    pub block_kernel: BestTime,
    /// The generator, general kernel.
    pub general_kernel: BestTime,
    /// The generator, lock-step group.
    pub lockstep_group: BestTime,
    /// The generator, lock-step group, on the portable kernel.
    pub lockstep_group_portable: BestTime,
    /// The instruction set of the lock-step kernel by default
    /// (`magsonde_sim::CpuPath::resolved_name`).
    pub kernel_path: &'static str,
    /// The engine on one thread.
    pub engine_1: BestTime,
    /// The engine on one thread, on the portable kernel.
    pub engine_1_portable: BestTime,
    /// The engine on `threads` threads.
    pub engine_n: BestTime,
    /// The engine's mean ratio Sf_p2p/Sf_avg at the first point.
    pub ratio_mean_engine: Option<f64>,
    /// The lock-step loop's mean ratio.
    pub ratio_mean_loop: f64,
    /// The load average before (Linux).
    pub load_average_before: Option<String>,
    /// The load average after (Linux).
    pub load_average_after: Option<String>,
    /// The peak resident memory (VmHWM, MiB; Linux).
    pub peak_rss_mib: Option<f64>,
}

/// Time per simulated sample (warm-up included), wall clock and process CPU.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// Wall-clock ns per simulated sample.
    pub wall_ns_per_sample: f64,
    /// CPU ns per simulated sample; `None` where per-thread CPU times are
    /// not available.
    pub cpu_ns_per_sample: Option<f64>,
}

/// One verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What is compared.
    pub what: &'static str,
    /// The measured ratio.
    pub value: f64,
    /// The target.
    pub target: f64,
    /// `value >= target`.
    pub pass: bool,
}

impl Check {
    fn new(what: &'static str, value: f64, target: f64) -> Self {
        Check {
            what,
            value,
            target,
            pass: value >= target,
        }
    }
}

/// Everything `magsonde bench` reports (its `--json` output).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// The workload.
    pub workload: &'static str,
    /// Simulated samples per trial.
    pub samples_per_trial: usize,
    /// Rounds.
    pub repeat: u32,
    /// Threads of the multi-threaded engine run.
    pub threads: usize,
    /// The load average before (Linux).
    pub load_average_before: Option<String>,
    /// The load average after (Linux).
    pub load_average_after: Option<String>,
    /// The lock-step hand loop.
    pub reference_loop: Figure,
    /// Its trials/s.
    pub reference_loop_trials_per_s: f64,
    /// The serial hand loop.
    pub reference_serial_loop: Figure,
    /// Its trials/s.
    pub reference_serial_loop_trials_per_s: f64,
    /// The generator, block kernel.
    pub generator_block_kernel: Figure,
    /// The generator, lock-step group.
    pub generator_lockstep_group: Figure,
    /// The generator, lock-step group, on the portable kernel.
    pub generator_lockstep_group_portable: Figure,
    /// The instruction set of the lock-step kernel by default: `"avx2"`
    /// or `"portable"`.
    pub kernel_path: &'static str,
    /// The generator, general kernel.
    pub generator_general_kernel: Figure,
    /// The engine on one thread.
    pub engine_1_thread: Figure,
    /// Its trials/s.
    pub engine_1_thread_trials_per_s: f64,
    /// The engine on one thread, on the portable kernel.
    pub engine_1_thread_portable: Figure,
    /// Its trials/s.
    pub engine_1_thread_portable_trials_per_s: f64,
    /// The engine on `threads` threads.
    pub engine_n_threads: Figure,
    /// Its trials/s.
    pub engine_n_threads_trials_per_s: f64,
    /// Engine trials per timed run.
    pub engine_trials: u64,
    /// Hand-loop trials per timed run.
    pub loop_trials: u64,
    /// The engine's mean ratio.
    pub ratio_mean_engine: Option<f64>,
    /// The hand loop's mean ratio.
    pub ratio_mean_loop: f64,
    /// Peak resident memory (MiB).
    pub peak_rss_mib: Option<f64>,
    /// The verdicts.
    pub checks: Vec<Check>,
}

impl BenchReport {
    /// The figures and verdicts of the measured times `t`: the lock-step
    /// loop against the serial loop, the engine on one thread against the
    /// lock-step loop (wall and CPU) and the serial loop (CPU), and with two
    /// threads the scaling.
    pub fn new(t: BenchTimes) -> Self {
        let lt = t.loop_trials as f64;
        let et = t.engine_trials as f64;
        let samples_loop = lt * t.samples_per_trial as f64;
        let samples_engine = et * t.samples_per_trial as f64;
        let ns = |s: f64, samples: f64| s * 1e9 / samples;
        let fig = |b: BestTime, samples: f64| Figure {
            wall_ns_per_sample: ns(b.0, samples),
            cpu_ns_per_sample: b.1.is_finite().then(|| ns(b.1, samples)),
        };
        let (t_loop, t_serial, t_1) = (t.lockstep_loop, t.serial_loop, t.engine_1);
        let loop_tps = lt / t_loop.0;
        let serial_tps = lt / t_serial.0;
        let (e1, en) = (et / t_1.0, et / t.engine_n.0);
        // CPU-time form of the first ratio: immune to waiting for a core.
        let cpu_ratio =
            (t_loop.1.is_finite() && t_1.1.is_finite()).then(|| (t_loop.1 / lt) / (t_1.1 / et));
        let lockstep_cpu =
            (t_loop.1.is_finite() && t_serial.1.is_finite()).then(|| t_serial.1 / t_loop.1);
        let mut checks = vec![Check::new(
            "lock-step loop / serial loop (trials/s, wall)",
            loop_tps / serial_tps,
            TARGET_LOCKSTEP_OVER_SERIAL,
        )];
        if let Some(v) = lockstep_cpu {
            checks.push(Check::new(
                "lock-step loop / serial loop (trials per CPU-s)",
                v,
                TARGET_LOCKSTEP_OVER_SERIAL,
            ));
        }
        checks.push(Check::new(
            "engine on 1 thread / lock-step loop (trials/s, wall)",
            e1 / loop_tps,
            TARGET_ENGINE_OVER_LOOP,
        ));
        if let Some(v) = cpu_ratio {
            checks.push(Check::new(
                "engine on 1 thread / lock-step loop (trials per CPU-s)",
                v,
                TARGET_ENGINE_OVER_LOOP,
            ));
        }
        if t_loop.1.is_finite() && t.engine_1_portable.1.is_finite() {
            checks.push(Check::new(
                "same, the engine on the portable kernel (trials per CPU-s)",
                (t_loop.1 / lt) / (t.engine_1_portable.1 / et),
                TARGET_ENGINE_OVER_LOOP,
            ));
        }
        if t_serial.1.is_finite() && t_1.1.is_finite() {
            checks.push(Check::new(
                "engine on 1 thread / serial loop (trials per CPU-s)",
                (t_serial.1 / lt) / (t_1.1 / et),
                TARGET_ENGINE_OVER_SERIAL,
            ));
        }
        if t.threads == 2 {
            checks.push(Check::new(
                "engine on 2 threads / on 1 thread (trials/s, wall)",
                en / e1,
                TARGET_SCALING_2T,
            ));
        }
        BenchReport {
            workload: t.workload,
            samples_per_trial: t.samples_per_trial,
            repeat: t.repeat,
            threads: t.threads,
            load_average_before: t.load_average_before,
            load_average_after: t.load_average_after,
            reference_loop: fig(t_loop, samples_loop),
            reference_loop_trials_per_s: loop_tps,
            reference_serial_loop: fig(t_serial, samples_loop),
            reference_serial_loop_trials_per_s: serial_tps,
            generator_block_kernel: fig(t.block_kernel, samples_loop),
            generator_lockstep_group: fig(t.lockstep_group, samples_loop),
            generator_lockstep_group_portable: fig(t.lockstep_group_portable, samples_loop),
            kernel_path: t.kernel_path,
            generator_general_kernel: fig(t.general_kernel, samples_loop),
            engine_1_thread: fig(t_1, samples_engine),
            engine_1_thread_trials_per_s: e1,
            engine_1_thread_portable: fig(t.engine_1_portable, samples_engine),
            engine_1_thread_portable_trials_per_s: et / t.engine_1_portable.0,
            engine_n_threads: fig(t.engine_n, samples_engine),
            engine_n_threads_trials_per_s: en,
            engine_trials: t.engine_trials,
            loop_trials: t.loop_trials,
            ratio_mean_engine: t.ratio_mean_engine,
            ratio_mean_loop: t.ratio_mean_loop,
            peak_rss_mib: t.peak_rss_mib,
            checks,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn times(threads: usize, cpu: f64) -> BenchTimes {
        BenchTimes {
            workload: "w",
            samples_per_trial: 1000,
            repeat: 1,
            threads,
            engine_trials: 200,
            loop_trials: 100,
            lockstep_loop: (1.0, cpu),
            serial_loop: (2.0, cpu * 2.0),
            block_kernel: (1.0, cpu),
            general_kernel: (1.0, cpu),
            lockstep_group: (1.0, cpu),
            lockstep_group_portable: (1.2, cpu * 1.2),
            kernel_path: "avx2",
            engine_1: (1.5, cpu * 1.5),
            engine_1_portable: (2.0, cpu * 2.0),
            engine_n: (1.0, cpu * 1.5),
            ratio_mean_engine: None,
            ratio_mean_loop: 0.85,
            load_average_before: None,
            load_average_after: None,
            peak_rss_mib: None,
        }
    }

    #[test]
    fn checks_follow_the_times() {
        let r = BenchReport::new(times(2, 1.0));
        // 100 trials × 1000 samples in 1 s: 10 µs per sample.
        assert_eq!(r.reference_loop.wall_ns_per_sample, 1e4);
        assert_eq!(r.reference_loop_trials_per_s, 100.0);
        assert_eq!(r.checks.len(), 7);
        // Lock-step over serial: 2.0, passes 1.8.
        assert_eq!(r.checks[0].value, 2.0);
        assert!(r.checks[0].pass);
        // Engine on 1 thread: 200/1.5 trials/s over 100: 1.33 ≥ 1.0.
        assert!((r.checks[2].value - 200.0 / 150.0).abs() < 1e-12);
        // The portable engine: 200/2 trials per CPU-s over 100: 1.0.
        assert_eq!(r.checks[4].value, 1.0);
        assert!(r.checks[4].pass);
        assert_eq!(r.engine_1_thread_portable_trials_per_s, 100.0);
        // Two threads over one: 1.5 < 1.9.
        assert!(!r.checks[6].pass);
        // Without CPU times: only the wall-clock verdicts, and no CPU figures.
        let r = BenchReport::new(times(1, f64::NAN));
        assert_eq!(r.checks.len(), 2);
        assert_eq!(r.reference_loop.cpu_ns_per_sample, None);
    }
}
