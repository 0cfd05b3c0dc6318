//! The lock-step multi-record kernel (`Simulator::stream_blocks_group`,
//! `stream_outputs_group`) against the single-record kernels: every record
//! of a group gives bit for bit the stages, outputs, block boundaries and
//! random draws of `Simulator::stream_blocks` / `stream_outputs` on its own
//! stream, for every configuration of `tests/block_kernel.rs` (lock-step
//! where the block kernel applies, one record at a time elsewhere), for
//! group sizes that are and are not multiples of `LANES`, and the streams
//! are left in the same state.

use magsonde_sim::sim::LANES;
use magsonde_sim::{
    Adc, Bandwidth, Discretization, Geometry, InitialState, Noise, NoisePlacement, RecordKey,
    RecordLength, RecordSpec, RollPhase, Rounding, SensorModel, Simulator, Transfer,
};
use rand::RngCore;

struct Case {
    name: &'static str,
    sensor: SensorModel,
    spec: RecordSpec,
    block_kernel: bool,
}

fn cases() -> Vec<Case> {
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

/// Per record: (start of each block, the stages of every sample as bits).
type Blocks = Vec<(Vec<usize>, Vec<[u64; 5]>)>;

fn push(v: &mut (Vec<usize>, Vec<[u64; 5]>), b: &magsonde_sim::SampleBlock<'_>) {
    v.0.push(b.start);
    for i in 0..b.len() {
        v.1.push([
            b.ideal[i].to_bits(),
            b.filtered[i].to_bits(),
            b.noisy[i].to_bits(),
            b.output[i].to_bits(),
            u64::from(b.clipped[i]),
        ]);
    }
}

fn angles(n: usize) -> Vec<f64> {
    (0..n).map(|r| -170.0 + 37.3 * r as f64).collect()
}

#[test]
fn group_equals_single_records_bit_for_bit() {
    let mut all = cases();
    all.push(Case {
        name: "second order exact, steady state (lock-step, order 2)",
        sensor: SensorModel::ideal(
            Geometry::new(75.0).unwrap(),
            Transfer::new(88.77, 82.0).unwrap(),
        )
        .with_bandwidth(
            Bandwidth::second_order(20.0, 0.5).unwrap(),
            Discretization::Exact,
        )
        .with_noise(Noise::white_sigma(0.5).unwrap()),
        spec: RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Samples(300))
            .unwrap()
            .with_warmup_samples(129)
            .unwrap()
            .with_roll_phase(RollPhase::Random)
            .unwrap(),
        block_kernel: true,
    });
    for case in all {
        let sim = Simulator::new(case.sensor.clone(), case.spec.clone()).unwrap();
        assert_eq!(sim.uses_block_kernel(), case.block_kernel, "{}", case.name);
        for n in [1, LANES - 1, LANES, LANES + 1, 12, 13] {
            let ang = angles(n);
            let key = |r: usize| RecordKey::new(5, 2, 77, r as u64);
            // One record at a time.
            let mut single: Blocks = Vec::new();
            let mut single_out: Vec<Vec<u64>> = Vec::new();
            let mut single_next = Vec::new();
            for (r, &a) in ang.iter().enumerate() {
                let mut v = (Vec::new(), Vec::new());
                let mut rng = key(r).rng();
                sim.stream_blocks(a, &mut rng, |b| push(&mut v, b)).unwrap();
                single.push(v);
                single_next.push(rng.next_u64());
                let mut o = Vec::new();
                sim.stream_outputs(a, &mut key(r).rng(), |b| {
                    o.extend(b.iter().map(|x| x.to_bits()))
                })
                .unwrap();
                single_out.push(o);
            }
            // Together.
            let mut rngs: Vec<_> = (0..n).map(|r| key(r).rng()).collect();
            let mut group: Blocks = vec![(Vec::new(), Vec::new()); n];
            sim.stream_blocks_group(&ang, &mut rngs, |r, b| push(&mut group[r], b))
                .unwrap();
            let group_next: Vec<u64> = rngs.iter_mut().map(|g| g.next_u64()).collect();
            let mut rngs: Vec<_> = (0..n).map(|r| key(r).rng()).collect();
            let mut group_out: Vec<Vec<u64>> = vec![Vec::new(); n];
            sim.stream_outputs_group(&ang, &mut rngs, |r, b| {
                group_out[r].extend(b.iter().map(|x| x.to_bits()))
            })
            .unwrap();
            for r in 0..n {
                assert_eq!(
                    group[r].0, single[r].0,
                    "{}: n {n} record {r}: blocks",
                    case.name
                );
                assert!(
                    group[r].1 == single[r].1,
                    "{}: n {n} record {r}: stages differ",
                    case.name
                );
                assert!(
                    group_out[r] == single_out[r],
                    "{}: n {n} record {r}: outputs differ",
                    case.name
                );
            }
            assert_eq!(
                group_next, single_next,
                "{}: n {n}: stream states",
                case.name
            );
        }
    }
}

#[test]
fn a_non_finite_angle_is_an_error_before_anything_is_emitted() {
    let case = &cases()[0];
    let sim = Simulator::new(case.sensor.clone(), case.spec.clone()).unwrap();
    let mut ang = angles(8);
    ang[6] = f64::NAN;
    let mut rngs: Vec<_> = (0..8).map(|r| RecordKey::new(1, 0, 0, r).rng()).collect();
    let mut emitted = 0;
    let err = sim.stream_outputs_group(&ang, &mut rngs, |_, _| emitted += 1);
    assert!(err.is_err());
    assert_eq!(emitted, 0);
}
