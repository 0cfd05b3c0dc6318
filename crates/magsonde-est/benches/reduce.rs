//! Throughput of the record reductions (`cargo bench -p magsonde-est --bench reduce`).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "bench code: a panic is how it reports a failure"
)]

use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use magsonde_est::reduce::{
    CycleWindow, Reduction, ReductionConfig, Series, SineFit4Config, reduce, sine_fit_3, sine_fit_4,
};
use std::f64::consts::TAU;

/// A noisy record with non-integer samples per cycle (P = 1000/12.345 ≈ 81.0).
fn record(n: usize) -> Vec<f64> {
    let (fs, f) = (1000.0, 12.345);
    (0..n)
        .map(|k| {
            let t = k as f64 / fs;
            84.0 + 11.0 * (TAU * f * t + 0.3).cos() + 0.2 * (12.9898 * k as f64).sin().fract()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("reduce");
    for n in [1024usize, 8192] {
        let y = record(n);
        let s = Series::new(&y, 1000.0).unwrap();
        let mut cfg = ReductionConfig::new(12.345);
        cfg.std_errors = false;
        for red in [
            Reduction::Mean,
            Reduction::Midrange,
            Reduction::PeakToPeak,
            Reduction::Rms,
        ] {
            g.bench_with_input(BenchmarkId::new(red.name(), n), &s, |b, s| {
                b.iter(|| reduce(black_box(s), red, &cfg).unwrap())
            });
        }
        let w = CycleWindow::new(n, 1000.0, 12.345).unwrap();
        g.bench_with_input(BenchmarkId::new("window_mean_cached", n), &y, |b, y| {
            b.iter(|| w.mean(black_box(y)).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("window_new", n), &n, |b, &n| {
            b.iter(|| CycleWindow::new(black_box(n), 1000.0, 12.345).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("sine3", n), &s, |b, s| {
            b.iter(|| sine_fit_3(black_box(s), 12.345).unwrap())
        });
        let nominal = SineFit4Config {
            start: magsonde_est::reduce::FrequencyStart::Nominal,
            ..Default::default()
        };
        g.bench_with_input(BenchmarkId::new("sine4_nominal_start", n), &s, |b, s| {
            b.iter(|| sine_fit_4(black_box(s), 12.3, &nominal).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("sine4_dft_start", n), &s, |b, s| {
            b.iter(|| sine_fit_4(black_box(s), 12.0, &SineFit4Config::default()).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
