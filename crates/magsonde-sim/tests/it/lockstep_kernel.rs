//! The lock-step multi-record kernel (`Simulator::stream_blocks_group`,
//! `stream_outputs_group`) against the single-record kernels: every record
//! of a group gives bit for bit the stages, outputs, block boundaries and
//! random draws of `Simulator::stream_blocks` / `stream_outputs` on its own
//! stream, for every configuration of `block_kernel::cases` (lock-step
//! where the block kernel applies, one record at a time elsewhere), for
//! group sizes that are and are not multiples of `LANES`, and the streams
//! are left in the same state; on the AVX2 copy of the kernel (where the
//! processor has AVX2) and on the portable one alike.

use magsonde_sim::sim::LANES;
use magsonde_sim::{
    Bandwidth, CpuPath, Discretization, Geometry, Noise, RecordKey, RecordLength, RecordSpec,
    RollPhase, SensorModel, Simulator, Transfer,
};
use rand::RngCore;

use crate::block_kernel::{Case, cases};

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
            // Together, on every instruction-set path (`magsonde_sim::cpu`).
            for path in [CpuPath::Auto, CpuPath::Portable] {
                let sim = sim.clone().with_cpu_path(path);
                let name = format!("{} ({})", case.name, path.resolved_name());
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
                        name
                    );
                    assert!(
                        group[r].1 == single[r].1,
                        "{}: n {n} record {r}: stages differ",
                        name
                    );
                    assert!(
                        group_out[r] == single_out[r],
                        "{}: n {n} record {r}: outputs differ",
                        name
                    );
                }
                assert_eq!(group_next, single_next, "{}: n {n}: stream states", name);
            }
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
