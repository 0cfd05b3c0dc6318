//! `RecordRng` is xoshiro256++: checked against Vigna's reference outputs and
//! against `rand_xoshiro::Xoshiro256PlusPlus` (another implementation, not
//! ours) in every method, and through the distributions the simulator draws
//! from.

use magsonde_sim::{RecordKey, RecordRng};
use rand::{Rng, RngCore, SeedableRng};
use rand_distr::{Distribution, Open01, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

fn seed_bytes(words: [u64; 4]) -> [u8; 32] {
    let mut seed = [0u8; 32];
    for (c, w) in seed.chunks_exact_mut(8).zip(words) {
        c.copy_from_slice(&w.to_le_bytes());
    }
    seed
}

/// Outputs of Vigna's `xoshiro256plusplus.c` from state (1, 2, 3, 4), as
/// quoted in `rand_xoshiro` 0.7's own reference test.
#[test]
fn vigna_reference_outputs() {
    let mut rng = RecordRng::from_seed(seed_bytes([1, 2, 3, 4]));
    let expected: [u64; 10] = [
        41_943_041,
        58_720_359,
        3_588_806_011_781_223,
        3_591_011_842_654_386,
        9_228_616_714_210_784_205,
        9_973_669_472_204_895_162,
        14_011_001_112_246_962_877,
        12_406_186_145_184_390_807,
        15_849_039_046_786_891_736,
        10_450_023_813_501_588_000,
    ];
    for e in expected {
        assert_eq!(rng.next_u64(), e);
    }
}

/// The seeds the tests use: record keys, small and large words, the
/// all-zero seed (which reseeds from `seed_from_u64(0)`).
fn seeds() -> Vec<[u8; 32]> {
    let mut v: Vec<[u8; 32]> = (0..6u64)
        .map(|r| seed_bytes(RecordKey::new(7, 1, 40 + r, r).seed_words()))
        .collect();
    v.push(seed_bytes([1, 0, 0, 0]));
    v.push(seed_bytes([u64::MAX; 4]));
    v.push([0; 32]);
    v
}

#[test]
fn every_method_matches_rand_xoshiro() {
    for seed in seeds() {
        let mut ours = RecordRng::from_seed(seed);
        let mut theirs = Xoshiro256PlusPlus::from_seed(seed);
        for k in 0..2_000 {
            match k % 4 {
                0 => assert_eq!(ours.next_u64(), theirs.next_u64()),
                1 => assert_eq!(ours.next_u32(), theirs.next_u32()),
                _ => {
                    // Odd lengths exercise the partial last word.
                    let n = 1 + k % 23;
                    let (mut a, mut b) = (vec![0u8; n], vec![0u8; n]);
                    ours.fill_bytes(&mut a);
                    theirs.fill_bytes(&mut b);
                    assert_eq!(a, b);
                }
            }
        }
    }
    for s in [0u64, 1, 524, u64::MAX] {
        let (mut a, mut b) = (
            RecordRng::seed_from_u64(s),
            Xoshiro256PlusPlus::seed_from_u64(s),
        );
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }
}

/// The draws of the simulator (normal deviates, the roll phase, the
/// random-walk and jitter deviates) are the same bits from either generator.
#[test]
fn distributions_draw_the_same_bits() {
    for seed in seeds() {
        let mut ours = RecordRng::from_seed(seed);
        let mut theirs = Xoshiro256PlusPlus::from_seed(seed);
        for _ in 0..50_000 {
            let a: f64 = StandardNormal.sample(&mut ours);
            let b: f64 = StandardNormal.sample(&mut theirs);
            assert_eq!(a.to_bits(), b.to_bits());
        }
        for _ in 0..1_000 {
            assert_eq!(
                ours.random::<f64>().to_bits(),
                theirs.random::<f64>().to_bits()
            );
            let (a, b): (f64, f64) = (Open01.sample(&mut ours), Open01.sample(&mut theirs));
            assert_eq!(a.to_bits(), b.to_bits());
            assert_eq!(ours.random_range(0..17u32), theirs.random_range(0..17u32));
        }
    }
}
