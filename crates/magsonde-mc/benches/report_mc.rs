//! The report-mc workload (issue 8, `scenarios/bench/report-mc.toml`):
//! the reference hand loop (serial and lock-step, issue 15), the generator
//! alone (one record at a time, and the trial's records together through
//! the lock-step kernel), and the engine per trial.
//!
//! ```text
//! cargo bench -p magsonde-mc --bench report_mc -- --warm-up-time 1 --measurement-time 3
//! ```
//!
//! Throughput is in simulated samples (warm-up included) for the loop and
//! the generator, in trials for the engine. `magsonde bench` reports the same
//! figures and their ratios in one run (docs/performance.md).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "bench code: a panic is how it reports a failure"
)]

use criterion::{Criterion, Throughput, black_box, criterion_group, criterion_main};
use magsonde_mc::bench::ReferenceWorkload;
use magsonde_mc::engine::{EngineConfig, NoObserver, run_in_pool};
use magsonde_mc::scenario::Scenario;
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;

const REPORT_MC: &str = include_str!("../../../scenarios/bench/report-mc.toml");

fn bench(c: &mut Criterion) {
    let reference = ReferenceWorkload::report_mc();
    let mut g = c.benchmark_group("report_mc");
    g.throughput(Throughput::Elements(reference.samples_per_trial() as u64));
    let mut t = 0u64;
    g.bench_function("reference_loop_trial", |b| {
        b.iter(|| {
            t += 1;
            black_box(reference.trial(8, t))
        })
    });
    let mut t = 0u64;
    g.bench_function("reference_lockstep_trial", |b| {
        b.iter(|| {
            t += 1;
            black_box(reference.trial_lockstep(8, t))
        })
    });

    let mut sc = Scenario::parse("report-mc.toml", REPORT_MC).expect("report-mc parses");
    let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone()).expect("simulator");
    g.throughput(Throughput::Elements(
        (reference.angles_deg.len() * (sim.kept_samples() + sim.discarded_samples())) as u64,
    ));
    let general = sim.clone().with_general_kernel();
    for (name, sim) in [
        ("generator_trial_block_kernel", &sim),
        ("generator_trial_general_kernel", &general),
    ] {
        let mut trial = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                trial += 1;
                let mut acc = 0.0;
                for (r, &angle) in reference.angles_deg.iter().enumerate() {
                    let mut rng = RecordKey::new(8, 0, trial, r as u64).rng();
                    sim.stream_blocks(black_box(angle), &mut rng, |b| {
                        acc += b.output.iter().sum::<f64>()
                    })
                    .expect("stream");
                }
                black_box(acc)
            })
        });
    }

    let mut trial = 0u64;
    g.bench_function("generator_trial_lockstep_group", |b| {
        b.iter(|| {
            trial += 1;
            let mut acc = 0.0;
            let mut rngs: Vec<_> = (0..reference.angles_deg.len())
                .map(|r| RecordKey::new(8, 0, trial, r as u64).rng())
                .collect();
            sim.stream_blocks_group(black_box(&reference.angles_deg), &mut rngs, |_, b| {
                acc += b.output.iter().sum::<f64>()
            })
            .expect("stream");
            black_box(acc)
        })
    });

    let trials = 500;
    sc.override_monte_carlo(Some(trials), None)
        .expect("override");
    let points = sc.points().expect("points");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let cfg = EngineConfig::default();
    g.throughput(Throughput::Elements(trials));
    g.sample_size(10);
    g.bench_function("engine_500_trials_1_thread", |b| {
        b.iter(|| black_box(run_in_pool(&pool, &points, &cfg, &mut NoObserver).expect("run")))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
