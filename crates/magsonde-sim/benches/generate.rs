//! ns/sample of a report-like record: fs 1000 Hz, spin 10 Hz, first-order
//! fc 16 Hz (ZOH), σ 0.5 after the filter, 8-bit nearest rounding,
//! 500 warm-up + 1000 kept samples.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "bench code: a panic is how it reports a failure"
)]

use criterion::{Criterion, Throughput, black_box, criterion_group, criterion_main};
use magsonde_sim::{
    Adc, Bandwidth, Discretization, Geometry, Noise, RecordKey, RecordLength, RecordSpec,
    RollPhase, Rounding, SensorModel, Simulator, Transfer,
};

fn report_like() -> Simulator {
    let sensor = SensorModel::ideal(
        Geometry::new(75.0).unwrap(),
        Transfer::new(88.77, 82.0).unwrap(),
    )
    .with_bandwidth(Bandwidth::first_order(16.0).unwrap(), Discretization::Exact)
    .with_noise(Noise::white_sigma(0.5).unwrap())
    .with_adc(Some(
        Adc::from_bits(8, 0.0, 256.0, Rounding::Nearest).unwrap(),
    ));
    let spec = RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Samples(1000))
        .and_then(|s| s.with_warmup_samples(500))
        .and_then(|s| s.with_roll_phase(RollPhase::Random))
        .unwrap();
    Simulator::new(sensor, spec).unwrap()
}

fn bench(c: &mut Criterion) {
    let sim = report_like();
    let simulated = (sim.kept_samples() + sim.discarded_samples()) as u64;
    let mut g = c.benchmark_group("generate");
    // Throughput per simulated sample (1500: warm-up included).
    g.throughput(Throughput::Elements(simulated));
    let mut rng = RecordKey::new(1, 0, 0, 0).rng();
    g.bench_function("report_like_stream", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            sim.stream(black_box(238.8), &mut rng, |s| acc += s.output)
                .unwrap();
            black_box(acc)
        })
    });
    g.bench_function("report_like_record_vecs", |b| {
        b.iter(|| black_box(sim.simulate_record(black_box(238.8), &mut rng).unwrap()))
    });
    // Same record without the random parts (phasor + filter only).
    let quiet = Simulator::new(
        sim.sensor()
            .clone()
            .with_noise(Noise::none())
            .with_adc(None),
        sim.spec().clone(),
    )
    .unwrap();
    g.bench_function("noise_free_no_adc_stream", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            quiet
                .stream(black_box(238.8), &mut rng, |s| acc += s.output)
                .unwrap();
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
