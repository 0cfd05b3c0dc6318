//! The timed items of `magsonde bench`, measured in this process: the
//! reference hand loops, the generator alone and the engine end to end, each
//! the best of a number of rounds that interleave the items (a burst of load
//! on a shared machine hits them alike). The caller supplies the process CPU
//! clock (the binary reads it from the operating system).

use std::hint::black_box;
use std::time::Instant;

use magsonde_sim::CpuPath;
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;

use super::ReferenceWorkload;
use super::results::{BenchTimes, BestTime};
use crate::analysis::Quantity;
use crate::engine::{self, EngineConfig, NoObserver, RunResult};
use crate::scenario::Scenario;

/// How much to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BenchPlan {
    /// Trials of each engine run.
    pub trials: u64,
    /// Trials of each hand loop and generator item.
    pub loop_trials: u64,
    /// Rounds; each item's best is kept.
    pub repeat: u32,
    /// Threads of the multi-threaded engine run; `None`: all cores.
    pub threads: Option<usize>,
}

/// A failure of the benchmark itself.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BenchError(pub String);

fn err(e: impl std::fmt::Display) -> BenchError {
    BenchError(e.to_string())
}

/// The process CPU time in seconds, where available.
pub type CpuClock<'a> = &'a dyn Fn() -> Option<f64>;

struct Timer<'a> {
    wall: Instant,
    cpu: Option<f64>,
    clock: CpuClock<'a>,
}

impl<'a> Timer<'a> {
    fn start(clock: CpuClock<'a>) -> Self {
        Timer {
            cpu: clock(),
            wall: Instant::now(),
            clock,
        }
    }

    fn stop(self, slot: &mut BestTime) {
        let wall = self.wall.elapsed().as_secs_f64();
        let cpu = match (self.cpu, (self.clock)()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        slot.0 = slot.0.min(wall);
        // f64::min ignores a NaN.
        slot.1 = slot.1.min(cpu);
    }
}

fn pool(n: usize) -> Result<rayon::ThreadPool, BenchError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| BenchError(format!("cannot start the worker threads: {e}")))
}

/// Measure every item on the report-mc scenario `sc` (its trials already
/// set to `plan.trials`). The load averages and the peak memory are left
/// `None` for the caller to fill in.
///
/// # Errors
/// A scenario the simulator or the engine rejects, or no worker threads.
pub fn measure(
    sc: &Scenario,
    plan: &BenchPlan,
    clock: CpuClock<'_>,
) -> Result<BenchTimes, BenchError> {
    let points = sc.points().map_err(err)?;
    let pool_1 = pool(1)?;
    let pool_n = pool(plan.threads.unwrap_or(0))?;
    let threads = pool_n.current_num_threads();
    let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone()).map_err(err)?;
    let general = sim.clone().with_general_kernel();
    let portable = sim.clone().with_cpu_path(CpuPath::Portable);
    let reference = ReferenceWorkload::report_mc();
    let angles = sc.experiment.record_angles();
    let cfg = EngineConfig::default();
    let cfg_portable = EngineConfig {
        cpu: CpuPath::Portable,
        ..EngineConfig::default()
    };
    let seed = sc.monte_carlo.seed;
    let n = plan.loop_trials;

    let mut t = Bests::default();
    let mut ratio_loop = 0.0;
    let mut last: Option<RunResult> = None;
    for _ in 0..plan.repeat {
        ratio_loop = time_hand_loops(&reference, (seed, n), clock, &mut t);
        for (slot, s) in [(&mut t.block, &sim), (&mut t.general, &general)] {
            time_records(s, &angles, n, clock, slot)?;
        }
        for (slot, s) in [(&mut t.group, &sim), (&mut t.group_portable, &portable)] {
            time_groups(s, &angles, n, clock, slot)?;
        }
        for (slot, p, c) in [
            (&mut t.engine_1, &pool_1, &cfg),
            (&mut t.engine_1_portable, &pool_1, &cfg_portable),
            (&mut t.engine_n, &pool_n, &cfg),
        ] {
            let timer = Timer::start(clock);
            let res = engine::run_in_pool(p, &points, c, &mut NoObserver).map_err(err)?;
            timer.stop(slot);
            last = Some(res);
        }
    }
    let ratio_engine = last.as_ref().and_then(|r| {
        r.points.first().and_then(|p| {
            p.rows
                .iter()
                .find(|row| row.quantity == Quantity::Ratio)
                .and_then(|row| row.mean)
        })
    });
    Ok(BenchTimes {
        workload: "report-mc (scenarios/bench/report-mc.toml)",
        samples_per_trial: reference.samples_per_trial(),
        repeat: plan.repeat,
        threads,
        engine_trials: plan.trials,
        loop_trials: plan.loop_trials,
        lockstep_loop: t.lockstep_loop,
        serial_loop: t.serial_loop,
        block_kernel: t.block,
        general_kernel: t.general,
        lockstep_group: t.group,
        lockstep_group_portable: t.group_portable,
        kernel_path: CpuPath::Auto.resolved_name(),
        engine_1: t.engine_1,
        engine_1_portable: t.engine_1_portable,
        engine_n: t.engine_n,
        ratio_mean_engine: ratio_engine,
        ratio_mean_loop: ratio_loop,
        load_average_before: None,
        load_average_after: None,
        peak_rss_mib: None,
    })
}

/// The best (wall, CPU) time of each item so far.
struct Bests {
    lockstep_loop: BestTime,
    serial_loop: BestTime,
    block: BestTime,
    general: BestTime,
    group: BestTime,
    group_portable: BestTime,
    engine_1: BestTime,
    engine_1_portable: BestTime,
    engine_n: BestTime,
}

impl Default for Bests {
    fn default() -> Self {
        let inf = (f64::INFINITY, f64::INFINITY);
        Bests {
            lockstep_loop: inf,
            serial_loop: inf,
            block: inf,
            general: inf,
            group: inf,
            group_portable: inf,
            engine_1: inf,
            engine_1_portable: inf,
            engine_n: inf,
        }
    }
}

/// One round of the two reference hand loops (`n` trials at `seed`, lock-step
/// then serial); returns the lock-step loop's mean ratio.
fn time_hand_loops(
    reference: &ReferenceWorkload,
    (seed, n): (u64, u64),
    clock: CpuClock<'_>,
    t: &mut Bests,
) -> f64 {
    let timer = Timer::start(clock);
    let mut sum = 0.0;
    for i in 0..n {
        sum += black_box(reference.trial_lockstep(seed, i)).ratio;
    }
    timer.stop(&mut t.lockstep_loop);
    let ratio_loop = sum / n as f64;

    let timer = Timer::start(clock);
    let mut sum = 0.0;
    for i in 0..n {
        sum += black_box(reference.trial(seed, i)).ratio;
    }
    timer.stop(&mut t.serial_loop);
    black_box(sum);
    ratio_loop
}

/// One round of the generator `s` alone, record by record, over `n` trials.
fn time_records(
    s: &Simulator,
    angles: &[f64],
    n: u64,
    clock: CpuClock<'_>,
    slot: &mut BestTime,
) -> Result<(), BenchError> {
    let timer = Timer::start(clock);
    let mut acc = 0.0;
    for i in 0..n {
        for (r, &angle) in angles.iter().enumerate() {
            let mut rng = RecordKey::new(1, 0, i, r as u64).rng();
            s.stream_outputs(angle, &mut rng, |out| acc += out.iter().sum::<f64>())
                .map_err(err)?;
        }
    }
    black_box(acc);
    timer.stop(slot);
    Ok(())
}

/// One round of the generator `s` alone, each trial's records in lock-step,
/// over `n` trials.
fn time_groups(
    s: &Simulator,
    angles: &[f64],
    n: u64,
    clock: CpuClock<'_>,
    slot: &mut BestTime,
) -> Result<(), BenchError> {
    let timer = Timer::start(clock);
    let mut acc = 0.0;
    let mut rngs = Vec::with_capacity(angles.len());
    for i in 0..n {
        rngs.clear();
        rngs.extend((0..angles.len()).map(|r| RecordKey::new(1, 0, i, r as u64).rng()));
        s.stream_outputs_group(angles, &mut rngs, |_, out| acc += out.iter().sum::<f64>())
            .map_err(err)?;
    }
    black_box(acc);
    timer.stop(slot);
    Ok(())
}
