//! The block kernel and the block quantizer against their per-sample
//! definitions: `Adc::quantize_block` is `Adc::quantize` element by element,
//! bit for bit (ties, signed zeros, NaN, infinities, saturation, every
//! rounding mode); `Simulator::stream_blocks` with the block kernel gives
//! bit for bit the records of the general per-sample kernel
//! (`with_general_kernel`) and of `Simulator::stream`, with the same random
//! draws, and `stream_outputs` / `Adc::quantize_values` the same outputs. The per-sample kernel is the reference: it is the chain of
//! docs/model.md written sample by sample.

use magsonde_sim::{
    Adc, Bandwidth, Discretization, Geometry, InitialState, Noise, NoisePlacement, RecordKey,
    RecordLength, RecordSpec, RollPhase, Rounding, SensorModel, Simulator, Transfer,
};

const ROUNDINGS: [Rounding; 4] = [
    Rounding::Nearest,
    Rounding::NearestEven,
    Rounding::Floor,
    Rounding::TowardZero,
];

fn adcs() -> Vec<Adc> {
    let mut v = Vec::new();
    for r in ROUNDINGS {
        v.push(Adc::from_bits(8, 0.0, 256.0, r).unwrap());
        v.push(
            Adc::from_lsb(1.0, r)
                .unwrap()
                .with_saturation(0.0, 255.0)
                .unwrap(),
        );
        v.push(
            Adc::from_bits(12, -5.0, 5.0, r)
                .unwrap()
                .with_offset(0.01)
                .unwrap(),
        );
        v.push(
            Adc::from_lsb(0.1, r)
                .unwrap()
                .with_saturation(-3.0, 3.0)
                .unwrap(),
        );
        v.push(Adc::from_lsb(0.25, r).unwrap()); // no saturation: per-sample path
        v.push(Adc::from_bits(32, -1e6, 1e6, r).unwrap());
    }
    v
}

fn inputs() -> Vec<f64> {
    let mut x = vec![
        0.0,
        -0.0,
        0.5,
        -0.5,
        1.5,
        -1.5,
        2.5,
        -2.5,
        0.49999999999999994,
        -0.49999999999999994,
        254.5,
        255.5,
        255.49999999999997,
        -0.7,
        0.7,
        1e-300,
        -1e-300,
        1e15,
        -1e15,
        4.5e15,
        -4.5e15,
        1e300,
        -1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        2.0f64.powi(51),
        2.0f64.powi(52) + 1.0,
        127.99999999999999,
        3.05,
        -3.05,
        2.95,
        0.05,
        0.15,
        -0.25,
    ];
    // A dense sweep across and beyond the ranges, with ties on every grid.
    for i in -4000..4000 {
        x.push(i as f64 * 0.0625 + 88.0);
        x.push(i as f64 * 0.0125);
        x.push((i as f64 * 0.37).sin() * 300.0);
    }
    x
}

#[test]
fn quantize_block_is_quantize_bit_for_bit() {
    let x = inputs();
    for adc in adcs() {
        let mut out = vec![0.0; x.len()];
        let mut clipped = vec![false; x.len()];
        // Odd block lengths exercise the vector remainders.
        let mut n_clipped = 0;
        let mut start = 0;
        for len in [1usize, 7, 128, 3, 1000, usize::MAX].into_iter().cycle() {
            if start >= x.len() {
                break;
            }
            let end = start.saturating_add(len).min(x.len());
            n_clipped += adc.quantize_block(
                &x[start..end],
                &mut out[start..end],
                &mut clipped[start..end],
            );
            start = end;
        }
        let mut expected_clipped = 0;
        for (i, &xi) in x.iter().enumerate() {
            let q = adc.quantize(xi);
            assert_eq!(
                out[i].to_bits(),
                q.value.to_bits(),
                "{adc:?} x = {xi:e}: block {} vs {}",
                out[i],
                q.value
            );
            assert_eq!(clipped[i], q.clipped, "{adc:?} x = {xi:e}");
            expected_clipped += usize::from(q.clipped);
        }
        assert_eq!(n_clipped, expected_clipped, "{adc:?}");
        // The flag-free form: the same values and count.
        let mut values = vec![0.0; x.len()];
        let mut n = 0;
        for (xs, vs) in x.chunks(100).zip(values.chunks_mut(100)) {
            n += adc.quantize_values(xs, vs);
        }
        let same = values
            .iter()
            .zip(&out)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same && n == expected_clipped, "{adc:?}: quantize_values");
    }
}

/// One configuration of the kernel tests (shared with `lockstep_kernel`).
pub(crate) struct Case {
    pub(crate) name: &'static str,
    pub(crate) sensor: SensorModel,
    pub(crate) spec: RecordSpec,
    pub(crate) block_kernel: bool,
}

/// Every configuration: the block kernel's and the general kernel's.
pub(crate) fn cases() -> Vec<Case> {
    let base = SensorModel::ideal(
        Geometry::new(75.0).unwrap(),
        Transfer::new(88.77, 82.0).unwrap(),
    );
    let fo = Bandwidth::first_order(16.0).unwrap();
    let adc8 = Adc::from_lsb(1.0, Rounding::Nearest)
        .unwrap()
        .with_saturation(0.0, 255.0)
        .unwrap();
    let spec = RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Samples(1000))
        .unwrap()
        .with_warmup_samples(500)
        .unwrap()
        .with_roll_phase(RollPhase::Random)
        .unwrap();
    let sigma = Noise::white_sigma(0.5).unwrap();
    vec![
        Case {
            name: "report-mc: matched first order, noise after, ADC",
            sensor: base
                .clone()
                .with_bandwidth(fo, Discretization::MatchedFirstOrder)
                .with_noise(sigma.clone())
                .with_adc(Some(adc8.clone())),
            spec: spec.clone(),
            block_kernel: true,
        },
        Case {
            name: "exact first order from rest, 8-bit ADC clipping, 333 samples",
            sensor: SensorModel::ideal(
                Geometry::new(75.0).unwrap(),
                Transfer::new(200.0, 300.0).unwrap(),
            )
            .with_bandwidth(fo, Discretization::Exact)
            .with_noise(sigma.clone())
            .with_adc(Some(
                Adc::from_bits(8, 0.0, 256.0, Rounding::Floor).unwrap(),
            )),
            spec: RecordSpec::new(0.46, 7.3, 977.0, RecordLength::Samples(333))
                .unwrap()
                .with_warmup_samples(77)
                .unwrap()
                .with_initial_state(InitialState::Rest),
            block_kernel: true,
        },
        Case {
            name: "no filter, no noise, no ADC, fixed phase",
            sensor: base.clone(),
            spec: RecordSpec::new(0.46, 10.0, 160.0, RecordLength::Cycles(2.5))
                .unwrap()
                .with_roll_phase(RollPhase::FixedRad(0.3))
                .unwrap(),
            block_kernel: true,
        },
        Case {
            name: "Butterworth 5 bilinear, drift, settling, no ADC",
            sensor: SensorModel::ideal(
                Geometry::new(60.0).unwrap().with_tilt_deg(3.0).unwrap(),
                Transfer::new(88.77, 82.0)
                    .unwrap()
                    .with_bias_drift(0.2)
                    .unwrap(),
            )
            .with_bandwidth(
                Bandwidth::butterworth(5, 30.0).unwrap(),
                Discretization::Bilinear,
            )
            .with_noise(sigma.clone()),
            spec: spec.clone().with_settling_s(0.25).unwrap(),
            block_kernel: true,
        },
        Case {
            name: "oversampling k = 4 (general kernel)",
            sensor: base
                .clone()
                .with_bandwidth(
                    Bandwidth::second_order(20.0, 0.5).unwrap(),
                    Discretization::Exact,
                )
                .with_noise(sigma.clone())
                .with_adc(Some(adc8.clone())),
            spec: spec.clone().with_oversampling(4).unwrap(),
            block_kernel: false,
        },
        Case {
            name: "noise before the filter (general kernel)",
            sensor: base
                .clone()
                .with_bandwidth(fo, Discretization::Exact)
                .with_noise(sigma.clone().with_placement(NoisePlacement::BeforeFilter))
                .with_adc(Some(adc8.clone())),
            spec: spec.clone(),
            block_kernel: false,
        },
        Case {
            name: "jitter and random walk (general kernel)",
            sensor: base
                .clone()
                .with_bandwidth(fo, Discretization::Exact)
                .with_noise(sigma.clone().with_bias_random_walk(0.3).unwrap())
                .with_adc(Some(adc8)),
            spec: spec.clone().with_jitter_s(1e-4).unwrap(),
            block_kernel: false,
        },
        Case {
            name: "spin-rate change (general kernel)",
            sensor: base
                .with_bandwidth(fo, Discretization::Exact)
                .with_noise(sigma.clone()),
            spec: spec.with_spin_rate_change(0.7).unwrap(),
            block_kernel: false,
        },
    ]
}

type Stages = Vec<[u64; 5]>;

fn blocks(sim: &Simulator, angle: f64, key: RecordKey) -> (Stages, usize, f64) {
    let mut v = Vec::new();
    let mut next = 0;
    let s = sim
        .stream_blocks(angle, &mut key.rng(), |b| {
            assert_eq!(b.start, next, "blocks are consecutive");
            assert!(!b.is_empty() && b.len() <= magsonde_sim::sim::BLOCK);
            next += b.len();
            for i in 0..b.len() {
                v.push([
                    b.ideal[i].to_bits(),
                    b.filtered[i].to_bits(),
                    b.noisy[i].to_bits(),
                    b.output[i].to_bits(),
                    u64::from(b.clipped[i]),
                ]);
            }
        })
        .unwrap();
    assert_eq!(v.len(), s.samples);
    (v, s.clipped_count, s.roll_phase_rad)
}

#[test]
fn block_kernel_equals_the_general_kernel_bit_for_bit() {
    for case in cases() {
        let sim = Simulator::new(case.sensor.clone(), case.spec.clone()).unwrap();
        assert_eq!(sim.uses_block_kernel(), case.block_kernel, "{}", case.name);
        let general = sim.clone().with_general_kernel();
        assert!(!general.uses_block_kernel());
        for (r, angle) in [238.8, 0.0, 180.0, 17.4, 343.7].into_iter().enumerate() {
            let key = RecordKey::new(8, 1, 2, r as u64);
            let a = blocks(&sim, angle, key);
            let b = blocks(&general, angle, key);
            assert_eq!(a, b, "{} at {angle}°", case.name);
            // `stream` is the same record sample by sample.
            let mut c = Vec::new();
            sim.stream(angle, &mut key.rng(), |s| {
                assert_eq!(s.index, c.len());
                c.push([
                    s.ideal.to_bits(),
                    s.filtered.to_bits(),
                    s.noisy.to_bits(),
                    s.output.to_bits(),
                    u64::from(s.clipped),
                ]);
            })
            .unwrap();
            assert_eq!(a.0, c, "{} at {angle}°: stream", case.name);
            // `stream_outputs` is the output stage, with the same count.
            let mut o = Vec::new();
            let s = sim
                .stream_outputs(angle, &mut key.rng(), |out| {
                    o.extend(out.iter().map(|v| v.to_bits()))
                })
                .unwrap();
            let want: Vec<u64> = a.0.iter().map(|st| st[3]).collect();
            assert_eq!(
                (o, s.clipped_count),
                (want, a.1),
                "{} at {angle}°: outputs",
                case.name
            );
        }
    }
}
