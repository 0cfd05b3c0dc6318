//! Randomness: the same RecordKey gives bit-identical records; any change of a
//! key field gives a different stream; no hidden RNG (a non-random config gives
//! the same bits with any RNG).

use std::collections::HashSet;

use magsonde_sim::{
    Adc, Bandwidth, Discretization, Noise, NoisePlacement, RecordKey, RollPhase, Rounding,
    Simulator, record_rng,
};
use rand::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn noisy_sim() -> Simulator {
    let sensor = crate::common::sensor75()
        .with_bandwidth(
            Bandwidth::butterworth(3, 16.0).unwrap(),
            Discretization::Exact,
        )
        .with_noise(
            Noise::white_sigma(0.5)
                .unwrap()
                .with_placement(NoisePlacement::BeforeFilter)
                .with_bias_random_walk(0.1)
                .unwrap(),
        )
        .with_adc(Some(
            Adc::from_bits(8, 0.0, 256.0, Rounding::Nearest).unwrap(),
        ));
    let spec = crate::common::spec(500)
        .with_roll_phase(RollPhase::Random)
        .and_then(|s| s.with_jitter_s(1e-5))
        .and_then(|s| s.with_warmup_samples(100))
        .unwrap();
    Simulator::new(sensor, spec).unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn same_key_same_bits() {
    let sim = noisy_sim();
    let key = RecordKey::new(2024, 3, 17, 5);
    let a = sim.simulate_record(214.1, &mut key.rng()).unwrap();
    let b = sim.simulate_record(214.1, &mut record_rng(&key)).unwrap();
    assert_eq!(bits(&a.noisy), bits(&b.noisy));
    assert_eq!(bits(&a.filtered), bits(&b.filtered));
    assert_eq!(bits(&a.output), bits(&b.output));
    assert_eq!(a.roll_phase_rad.to_bits(), b.roll_phase_rad.to_bits());
    // Streaming gives the same samples as the collecting call.
    let mut streamed = Vec::new();
    sim.stream(214.1, &mut key.rng(), |s| streamed.push(s.filtered))
        .unwrap();
    assert_eq!(bits(&streamed), bits(&a.filtered));
}

#[test]
fn different_keys_different_streams() {
    let sim = noisy_sim();
    let base = RecordKey::new(2024, 3, 17, 5);
    let variants = [
        RecordKey { seed: 2025, ..base },
        RecordKey {
            sweep_point: 4,
            ..base
        },
        RecordKey { trial: 18, ..base },
        RecordKey { record: 6, ..base },
    ];
    let a = sim.simulate_record(214.1, &mut base.rng()).unwrap();
    for k in variants {
        let b = sim.simulate_record(214.1, &mut k.rng()).unwrap();
        assert_ne!(bits(&a.filtered), bits(&b.filtered), "{k:?}");
        assert_ne!(a.roll_phase_rad, b.roll_phase_rad, "{k:?}");
    }
}

/// The key → seed map is a bijection; check on a 4⁴ × 4 grid (including fields
/// swapped between positions) that seeds and first outputs are all distinct.
#[test]
fn key_grid_gives_distinct_seeds_and_outputs() {
    let vals = [0u64, 1, 2, u64::MAX];
    let mut seeds = HashSet::new();
    let mut firsts = HashSet::new();
    let mut n = 0;
    for &a in &vals {
        for &b in &vals {
            for &c in &vals {
                for &d in &vals {
                    let k = RecordKey::new(a, b, c, d);
                    assert!(seeds.insert(k.seed_words()));
                    assert!(firsts.insert(k.rng().next_u64()));
                    n += 1;
                }
            }
        }
    }
    assert_eq!(seeds.len(), n);
    // The seed is exactly what is fed to Xoshiro256PlusPlus::from_seed.
    let k = RecordKey::new(7, 8, 9, 10);
    let mut seed = [0u8; 32];
    for (c, w) in seed.chunks_exact_mut(8).zip(k.seed_words()) {
        c.copy_from_slice(&w.to_le_bytes());
    }
    assert_eq!(
        Xoshiro256PlusPlus::from_seed(seed).next_u64(),
        k.rng().next_u64()
    );
}

/// A configuration without any random feature draws nothing: any RNG gives the
/// same bits (no hidden RNG dependence).
#[test]
fn deterministic_config_ignores_rng() {
    let sim = Simulator::new(
        crate::common::sensor75()
            .with_bandwidth(Bandwidth::first_order(16.0).unwrap(), Discretization::Exact),
        crate::common::spec(300),
    )
    .unwrap();
    let a = sim
        .simulate_record(30.0, &mut RecordKey::new(1, 2, 3, 4).rng())
        .unwrap();
    let b = sim
        .simulate_record(30.0, &mut rand_xoshiro::SplitMix64::seed_from_u64(99))
        .unwrap();
    assert_eq!(bits(&a.output), bits(&b.output));
}
