//! Per-record random streams derived from a [`RecordKey`].
//!
//! Every record's randomness (noise, random-walk steps, jitter, random roll
//! phase) comes from one xoshiro256++ [`RecordRng`] whose 256-bit seed is a function
//! of the key `(seed, sweep_point, trial, record)` only. Records can therefore be
//! generated in any order, on any thread, and reproduced one at a time.
//!
//! # Mixing
//!
//! Let `g(x) = SplitMix64(x)`: the SplitMix64 step `x + 0x9E3779B97F4A7C15`
//! followed by its output finalizer (xor-shift/multiply by
//! `0xBF58476D1CE4E5B9`, `0x94D049BB133111EB`). Both parts are bijections of
//! `u64`, so `g` is a bijection. With `(k0, k1, k2, k3) = (seed, sweep_point,
//! trial, record)` the seed words are built in two passes:
//!
//! ```text
//! forward:  s0 = g(k0 ^ C0),  s1 = g(k1 ^ s0 ^ C1),  s2 = g(k2 ^ s1 ^ C2),  s3 = g(k3 ^ s2 ^ C3)
//! backward: w3 = g(s3),       w2 = g(s2 ^ w3),       w1 = g(s1 ^ w2),       w0 = g(s0 ^ w1)
//! ```
//!
//! (`Ci` are fixed domain-separation constants.) Each pass is triangular in
//! bijections, hence the map from the 256-bit key to the 256-bit seed
//! `(w0, w1, w2, w3)` is a **bijection**: two different keys can never give the
//! same generator state, and after the backward pass every seed word depends on
//! all four key fields (no two keys share a seed word by construction of a
//! one-field change). The seed words are written little-endian into the 32-byte
//! seed of xoshiro256++ ([`RecordRng::from_seed`]). (The single key that would
//! map to the all-zero state, which xoshiro forbids, reseeds from
//! `seed_from_u64(0)`, as `rand_xoshiro` does.)
//!
//! # The generator
//!
//! [`RecordRng`] is xoshiro256++ (Blackman & Vigna): the stream of
//! `rand_xoshiro::Xoshiro256PlusPlus` for the same seed, bit for bit, in every
//! method (`next_u32`, `next_u64`, `fill_bytes`, `from_seed`,
//! `seed_from_u64`; `crates/magsonde-sim/tests/it/record_rng.rs` compares
//! them, and checks Vigna's reference outputs). It is written here rather
//! than taken from `rand_xoshiro` for one reason: the lock-step kernel
//! advances the streams of four records in the lanes of one vector
//! register, which needs the four state words, and `rand_xoshiro` keeps
//! them private.
//!
//! No global, thread-local or OS-seeded RNG is used anywhere in this crate; the
//! simulation functions accept any `&mut impl Rng`.

use rand::{RngCore, SeedableRng};
use serde::Serialize;

/// Identifies one record of a Monte Carlo study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize)]
pub struct RecordKey {
    /// Master seed of the study.
    pub seed: u64,
    /// Index of the sweep point (e.g. spin-frequency setting).
    pub sweep_point: u64,
    /// Monte Carlo trial index.
    pub trial: u64,
    /// Record index within the trial (e.g. angle index).
    pub record: u64,
}

impl RecordKey {
    /// Convenience constructor.
    pub fn new(seed: u64, sweep_point: u64, trial: u64, record: u64) -> Self {
        Self {
            seed,
            sweep_point,
            trial,
            record,
        }
    }

    /// The 256-bit generator seed for this key (see the module docs).
    pub fn seed_words(&self) -> [u64; 4] {
        const C: [u64; 4] = [
            0x6d61_6773_6f6e_6465, // "magsonde"
            0x7377_6565_702d_7074, // "sweep-pt"
            0x7472_6961_6c2d_6964, // "trial-id"
            0x7265_636f_7264_2d69, // "record-i"
        ];
        let s0 = splitmix64(self.seed ^ C[0]);
        let s1 = splitmix64(self.sweep_point ^ s0 ^ C[1]);
        let s2 = splitmix64(self.trial ^ s1 ^ C[2]);
        let s3 = splitmix64(self.record ^ s2 ^ C[3]);
        let w3 = splitmix64(s3);
        let w2 = splitmix64(s2 ^ w3);
        let w1 = splitmix64(s1 ^ w2);
        let w0 = splitmix64(s0 ^ w1);
        [w0, w1, w2, w3]
    }

    /// The record's random stream: a [`RecordRng`] seeded with
    /// [`RecordKey::seed_words`].
    pub fn rng(&self) -> RecordRng {
        record_rng(self)
    }
}

/// Returns the [`RecordRng`] stream of `key` (see the module docs).
pub fn record_rng(key: &RecordKey) -> RecordRng {
    let words = key.seed_words();
    let mut seed = [0u8; 32];
    for (chunk, w) in seed.chunks_exact_mut(8).zip(words) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
    RecordRng::from_seed(seed)
}

/// The xoshiro256++ generator of a record (see the module docs): 256 bits
/// of state `s = (s0, s1, s2, s3)`, never all zero. One step returns
///
/// ```text
/// out = rotl(s0 + s3, 23) + s0
/// t = s1 << 17;  s2 ^= s0;  s3 ^= s1;  s1 ^= s2;  s0 ^= s3;  s2 ^= t;  s3 = rotl(s3, 45)
/// ```
///
/// (additions modulo 2⁶⁴). `next_u32` is the upper half of `next_u64`.
///
/// # References
/// D. Blackman and S. Vigna, "Scrambled linear pseudorandom number
/// generators", ACM Trans. Math. Softw. 47 (2021); `xoshiro256plusplus.c`
/// (public domain), <https://prng.di.unimi.it/>.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordRng {
    s: [u64; 4],
}

impl RecordRng {
    /// The state words `(s0, s1, s2, s3)`, for the lock-step kernel.
    #[inline(always)]
    pub(crate) fn words(&self) -> [u64; 4] {
        self.s
    }

    /// A generator at state `s` (not all zero: every state a generator
    /// reaches from a valid one is valid).
    #[inline(always)]
    pub(crate) fn from_words(s: [u64; 4]) -> Self {
        debug_assert!(s != [0; 4], "xoshiro's all-zero state");
        Self { s }
    }
}

impl RngCore for RecordRng {
    #[inline]
    fn next_u32(&mut self) -> u32 {
        // The upper bits, as rand_xoshiro (the lowest have linear dependencies).
        (self.next_u64() >> 32) as u32
    }

    #[inline(always)]
    fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    #[inline]
    fn fill_bytes(&mut self, dest: &mut [u8]) {
        rand::rand_core::impls::fill_bytes_via_next(self, dest);
    }
}

impl SeedableRng for RecordRng {
    type Seed = [u8; 32];

    /// The state is the seed's four little-endian words; the all-zero seed
    /// gives `seed_from_u64(0)`.
    fn from_seed(seed: [u8; 32]) -> Self {
        if seed == [0; 32] {
            return Self::seed_from_u64(0);
        }
        let mut s = [0u64; 4];
        for (w, chunk) in s.iter_mut().zip(seed.chunks_exact(8)) {
            let mut b = [0u8; 8];
            b.copy_from_slice(chunk);
            *w = u64::from_le_bytes(b);
        }
        Self { s }
    }

    /// The state is four successive SplitMix64 outputs from state `seed`.
    fn seed_from_u64(seed: u64) -> Self {
        let mut x = seed;
        let s = std::array::from_fn(|_| {
            let w = splitmix64(x);
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            w
        });
        Self { s }
    }
}

/// One SplitMix64 step applied to state `x`: returns the output for state
/// `x + 0x9E3779B97F4A7C15`. A bijection of `u64`.
///
/// Reference: S. Vigna, `splitmix64.c` (public domain), <https://prng.di.unimi.it/>.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 reference outputs for seed 1477776061723855037, as produced by
    /// Vigna's reference implementation (dsiutils 2.5.1) and quoted in
    /// `rand_xoshiro` 0.7's own `splitmix64` test.
    #[test]
    fn splitmix64_reference_values() {
        let expected: [u64; 3] = [
            1_985_237_415_132_408_290,
            2_979_275_885_539_914_483,
            13_511_426_838_097_143_398,
        ];
        let mut state: u64 = 1_477_776_061_723_855_037;
        for e in expected {
            assert_eq!(splitmix64(state), e);
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        }
    }
}
