//! Standard normal deviates for four records at once: four xoshiro256++
//! streams ([`RecordRng`]) advanced in the lanes of one AVX2 register, each
//! lane giving exactly the deviates `rand_distr::StandardNormal` draws from
//! that stream alone.
//!
//! # The algorithm
//!
//! `rand_distr` 0.5 samples `StandardNormal` with the Marsaglia–Tsang
//! ziggurat of 256 layers. With `b` the next 64-bit output of the stream:
//!
//! ```text
//! i = b mod 256                      layer
//! u = 2·(1 + (b >> 12)/2⁵²) − 3      uniform on [−1, 1), from the upper 52 bits
//! x = u · X[i]
//! |x| < X[i+1]  ⇒  return x          (the fast path, ~98.5 % of draws)
//! otherwise: the tail (i = 0) or the wedge test, which draw more from the stream
//! ```
//!
//! `X[0] > X[1] = R > … > X[255] > X[256] = 0` are the layer edges (`R` ≈
//! 3.654 is where the tail begins). Each lane here computes the fast path
//! for its own next output, all four at once. A lane that misses it (about
//! 6 % of steps have at least one) goes back to its state before that
//! output and draws the deviate with `StandardNormal` itself, which takes
//! the same fast-path miss and then the slow path, from the lane's own
//! stream. Every lane therefore makes exactly the draws, and gets exactly
//! the values, of `StandardNormal` on its stream; only the four streams'
//! interleaving changes, and they share nothing.
//!
//! # The table
//!
//! `rand_distr` keeps `X` private. It is read back from `rand_distr`
//! itself ([`table`]): a stream whose next output is `2⁶² + i` gives
//! `u = −½` in layer `i`, and `StandardNormal` returns `−X[i]/2` exactly
//! (through the fast path, or for the top layer `i = 255` through the wedge
//! test with a uniform of `1 − 2⁻⁵³` from the next output). The table is
//! then checked against `StandardNormal` on whole streams. If anything
//! does not match (a `rand_distr` with another algorithm), [`table`]
//! returns `None` and the kernels draw lane by lane.
//!
//! # Why not a crate
//!
//! No crate samples several independent streams per vector register with
//! `rand_distr`'s bits; the `rand` ecosystem's vector support generates one
//! stream's numbers in blocks, which would change every stream.
//!
//! # References
//! G. Marsaglia and W. W. Tsang, "The Ziggurat Method for Generating Random
//! Variables", J. Stat. Softw. 5(8) (2000); `rand_distr` 0.5,
//! `utils::ziggurat` and `normal::StandardNormal`.

use std::sync::OnceLock;

use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};

use crate::rng::RecordRng;

/// The layer edges `X[0..=256]` of `rand_distr`'s normal ziggurat, and
/// the same as pairs `(X[i], X[i+1])` (one 16-byte load per lane in the
/// AVX2 form).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ZigTable {
    pub(crate) x: [f64; 257],
    pairs: [[f64; 2]; 256],
}

impl ZigTable {
    fn new(x: [f64; 257]) -> Self {
        Self {
            x,
            pairs: std::array::from_fn(|i| [x[i], x[i + 1]]),
        }
    }
}

/// The state words of four streams, `w[k][lane]` (word `k` of every lane
/// in one row: one AVX2 register per row).
pub(crate) fn lane_words(rngs: &[RecordRng]) -> [[u64; 4]; 4] {
    std::array::from_fn(|k| std::array::from_fn(|l| rngs[l].words()[k]))
}

/// Lane `l`'s stream from the state words `w` of [`lane_words`].
pub(crate) fn lane_rng(w: &[[u64; 4]; 4], l: usize) -> RecordRng {
    RecordRng::from_words([w[0][l], w[1][l], w[2][l], w[3][l]])
}

/// Writes `g`'s state into lane `l` of `w`.
fn set_lane(w: &mut [[u64; 4]; 4], l: usize, g: &RecordRng) {
    for (wk, s) in w.iter_mut().zip(g.words()) {
        wk[l] = s;
    }
}

/// The table read back from `rand_distr` and checked (module docs), once
/// per process; `None` if `rand_distr` does not sample as described.
pub(crate) fn table() -> Option<&'static ZigTable> {
    static TABLE: OnceLock<Option<ZigTable>> = OnceLock::new();
    TABLE
        .get_or_init(|| probe().filter(draws_like_rand_distr))
        .as_ref()
}

/// A stream that returns the scripted outputs, then repeats the last.
struct Scripted {
    out: [u64; 2],
    used: usize,
}

impl RngCore for Scripted {
    fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }

    fn next_u64(&mut self) -> u64 {
        let v = self.out[self.used.min(1)];
        self.used += 1;
        v
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        rand::rand_core::impls::fill_bytes_via_next(self, dest);
    }
}

/// Reads `X` from `StandardNormal` (module docs). `None` unless every
/// layer came back in at most two outputs as a positive, strictly
/// decreasing edge.
fn probe() -> Option<ZigTable> {
    let mut x = [0.0; 257];
    for (i, xi) in x.iter_mut().take(256).enumerate() {
        let mut s = Scripted {
            out: [(1 << 62) | i as u64, u64::MAX],
            used: 0,
        };
        let z: f64 = StandardNormal.sample(&mut s);
        if s.used > 2 {
            return None;
        }
        *xi = -2.0 * z;
    }
    let decreasing = x.windows(2).all(|w| w[0] > w[1]);
    (decreasing && x[255] > 0.0).then_some(ZigTable::new(x))
}

/// The fast path for one output `b`: `Some(x)` when it accepts.
#[inline(always)]
fn fast(t: &ZigTable, b: u64) -> Option<f64> {
    let i = (b & 0xff) as usize;
    let u = f64::from_bits((b >> 12) | 0x4000_0000_0000_0000) - 3.0;
    let x = u * t.x[i];
    (x.abs() < t.x[i + 1]).then_some(x)
}

/// One deviate from `g` by the lane algorithm in scalar form: the fast
/// path, else `StandardNormal` from the state before.
fn lane_deviate(t: &ZigTable, g: &mut RecordRng) -> f64 {
    let before = g.clone();
    match fast(t, g.next_u64()) {
        Some(x) => x,
        None => {
            *g = before;
            StandardNormal.sample(g)
        }
    }
}

/// Whether the lane algorithm with table `t` gives `StandardNormal`'s
/// deviates and leaves the same state, on a few thousand draws of three
/// streams (about 90 slow paths).
fn draws_like_rand_distr(t: &ZigTable) -> bool {
    (1..=3u64).all(|seed| {
        let mut a = RecordRng::from_words([seed, 0x9E37_79B9_7F4A_7C15, seed << 32, !seed]);
        let mut b = a.clone();
        (0..2_000).all(|_| {
            let z: f64 = StandardNormal.sample(&mut a);
            lane_deviate(t, &mut b).to_bits() == z.to_bits()
        }) && a == b
    })
}

/// Redraws the lanes whose bit is set in `miss` with `StandardNormal`
/// from `w` (the state words `w[k][lane]`, at the state before the output
/// those lanes missed), writing their deviates to `z` and their new states
/// back to `w`.
#[cold]
#[inline(never)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn slow_lanes(w: &mut [[u64; 4]; 4], miss: i32, z: &mut [f64; 4]) {
    for (l, zl) in z.iter_mut().enumerate() {
        if miss & (1 << l) != 0 {
            let mut g = lane_rng(w, l);
            *zl = StandardNormal.sample(&mut g);
            set_lane(w, l, &g);
        }
    }
}

/// The lock-step kernel's noise step: `out[r][k] = y[k][r] + σ·z` for
/// every kept step `k` and lane `r`, `z` the next deviate of lane `r`'s
/// stream (state words `w[·][r]`, advanced). Portable form: the streams
/// one after another, the order of [`noisy_lanes_avx2`]'s arithmetic.
#[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
pub(crate) fn noisy_lanes_portable(
    w: &mut [[u64; 4]; 4],
    t: &ZigTable,
    y: &[[f64; 4]],
    sigma: f64,
    out: &mut [[f64; crate::sim::BLOCK]; 4],
) {
    for (r, o) in out.iter_mut().enumerate() {
        let mut g = lane_rng(w, r);
        for (ok, yk) in o.iter_mut().zip(y) {
            *ok = yk[r] + sigma * lane_deviate(t, &mut g);
        }
        set_lane(w, r, &g);
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::noisy_lanes_avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{ZigTable, slow_lanes};

    use crate::sim::BLOCK;

    #[target_feature(enable = "avx2")]
    #[inline]
    fn load(a: [u64; 4]) -> __m256i {
        _mm256_set_epi64x(a[3] as i64, a[2] as i64, a[1] as i64, a[0] as i64)
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn words(v: __m256i) -> [u64; 4] {
        [
            _mm256_extract_epi64::<0>(v) as u64,
            _mm256_extract_epi64::<1>(v) as u64,
            _mm256_extract_epi64::<2>(v) as u64,
            _mm256_extract_epi64::<3>(v) as u64,
        ]
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn values(v: __m256d) -> [f64; 4] {
        let lo = _mm256_castpd256_pd128(v);
        let hi = _mm256_extractf128_pd::<1>(v);
        [
            _mm_cvtsd_f64(lo),
            _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo)),
            _mm_cvtsd_f64(hi),
            _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi)),
        ]
    }

    /// `rotl(v, K)` per 64-bit lane (`L = 64 − K`).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn rotl<const K: i32, const L: i32>(v: __m256i) -> __m256i {
        _mm256_or_si256(_mm256_slli_epi64::<K>(v), _mm256_srli_epi64::<L>(v))
    }

    /// [`super::noisy_lanes_portable`] with the four streams in the lanes
    /// of AVX2 registers: per step one xoshiro256++ step and one fast path
    /// for all lanes (module docs), the lanes that miss it redrawn by
    /// [`slow_lanes`]. The same bits.
    #[target_feature(enable = "avx2")]
    pub(crate) fn noisy_lanes_avx2(
        w: &mut [[u64; 4]; 4],
        t: &ZigTable,
        y: &[[f64; 4]],
        sigma: f64,
        out: &mut [[f64; BLOCK]; 4],
    ) {
        let pairs = &t.pairs;
        let (mut s0, mut s1, mut s2, mut s3) = (load(w[0]), load(w[1]), load(w[2]), load(w[3]));
        let exponent = _mm256_set1_epi64x(0x4000_0000_0000_0000);
        let three = _mm256_set1_pd(3.0);
        let layer = _mm256_set1_epi64x(0xff);
        let sign = _mm256_set1_pd(-0.0);
        let sig = _mm256_set1_pd(sigma);
        for (k, yk) in y.iter().enumerate().take(BLOCK) {
            let before = (s0, s1, s2, s3);
            // out = rotl(s0 + s3, 23) + s0, then the state update.
            let b = _mm256_add_epi64(rotl::<23, 41>(_mm256_add_epi64(s0, s3)), s0);
            let t17 = _mm256_slli_epi64::<17>(s1);
            s2 = _mm256_xor_si256(s2, s0);
            s3 = _mm256_xor_si256(s3, s1);
            s1 = _mm256_xor_si256(s1, s2);
            s0 = _mm256_xor_si256(s0, s3);
            s2 = _mm256_xor_si256(s2, t17);
            s3 = rotl::<45, 19>(s3);
            // The fast path of every lane.
            let u = _mm256_sub_pd(
                _mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64::<12>(b), exponent)),
                three,
            );
            let i = words(_mm256_and_si256(b, layer)).map(|i| i as usize & 0xff);
            let pair = |l: usize| _mm_set_pd(pairs[i[l]][1], pairs[i[l]][0]);
            // (X[i], X[i+1]) of lanes 0 and 2, and of lanes 1 and 3, then
            // the edges and the next edges of the four lanes.
            let p02 = _mm256_set_m128d(pair(2), pair(0));
            let p13 = _mm256_set_m128d(pair(3), pair(1));
            let edge = _mm256_unpacklo_pd(p02, p13);
            let next = _mm256_unpackhi_pd(p02, p13);
            let x = _mm256_mul_pd(u, edge);
            let hit = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(sign, x), next);
            let mask = _mm256_movemask_pd(hit);
            let z = if mask == 0xf {
                x
            } else {
                // The lanes that hit keep their new state; the others go
                // back to the state before this output.
                let h = _mm256_castpd_si256(hit);
                let mut ws = [
                    words(_mm256_blendv_epi8(before.0, s0, h)),
                    words(_mm256_blendv_epi8(before.1, s1, h)),
                    words(_mm256_blendv_epi8(before.2, s2, h)),
                    words(_mm256_blendv_epi8(before.3, s3, h)),
                ];
                let mut z = values(x);
                slow_lanes(&mut ws, !mask & 0xf, &mut z);
                (s0, s1, s2, s3) = (load(ws[0]), load(ws[1]), load(ws[2]), load(ws[3]));
                _mm256_set_pd(z[3], z[2], z[1], z[0])
            };
            // y + σ·z per lane, a multiply then an add (no FMA).
            let yv = _mm256_set_pd(yk[3], yk[2], yk[1], yk[0]);
            let v = values(_mm256_add_pd(yv, _mm256_mul_pd(sig, z)));
            for (o, vr) in out.iter_mut().zip(v) {
                o[k] = vr;
            }
        }
        *w = [words(s0), words(s1), words(s2), words(s3)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::{Avx2, CpuPath};
    use crate::rng::RecordKey;
    use crate::sim::BLOCK;

    #[test]
    fn the_table_is_read_back_and_checked() {
        let t = table().expect("rand_distr samples as the module docs say");
        assert_eq!(t.x[256], 0.0);
        // R, where the tail begins, as rand_distr documents it.
        assert_eq!(t.x[1], 3.654_152_885_361_009);
        assert!(t.x.windows(2).all(|w| w[0] > w[1]));
    }

    /// A table with one edge off is refused by the check on whole streams.
    #[test]
    fn a_wrong_table_is_refused() {
        let mut t = table().expect("table").clone();
        t.x[128] = f64::from_bits(t.x[128].to_bits() - 1);
        assert!(!draws_like_rand_distr(&t));
    }

    /// Both forms against `StandardNormal` on four record streams, over
    /// 60 blocks, for several σ: the same outputs and the same states; the
    /// draws include slow paths and the tail.
    #[test]
    fn lanes_give_standard_normal_per_stream() {
        let t = table().expect("table");
        let keys: [RecordRng; 4] = std::array::from_fn(|r| RecordKey::new(3, 1, 2, r as u64).rng());
        let y: Vec<[f64; 4]> = (0..BLOCK)
            .map(|k| std::array::from_fn(|r| (k * 4 + r) as f64 * 0.37 - 90.0))
            .collect();
        let (mut tails, mut misses) = (0, 0);
        for sigma in [0.25, 1.0, 3.0] {
            let mut reference = keys.clone();
            let mut w = lane_words(&keys);
            let mut wp = w;
            for block in 0..60 {
                // A short block now and then, as at the end of a record.
                let n = if block % 7 == 3 { 37 } else { BLOCK };
                let mut expected = [[0.0; BLOCK]; 4];
                for (r, g) in reference.iter_mut().enumerate() {
                    for k in 0..n {
                        let b = g.clone().next_u64();
                        if fast(t, b).is_none() {
                            misses += 1;
                            tails += usize::from(b & 0xff == 0);
                        }
                        let z: f64 = StandardNormal.sample(g);
                        expected[r][k] = y[k][r] + sigma * z;
                    }
                }
                let mut got = [[0.0; BLOCK]; 4];
                let mut got_p = [[0.0; BLOCK]; 4];
                match Avx2::detect(CpuPath::Auto) {
                    Some(a) => a.noisy_lanes(&mut w, t, &y[..n], sigma, &mut got),
                    None => noisy_lanes_portable(&mut w, t, &y[..n], sigma, &mut got),
                }
                noisy_lanes_portable(&mut wp, t, &y[..n], sigma, &mut got_p);
                for r in 0..4 {
                    for k in 0..n {
                        assert_eq!(
                            got[r][k].to_bits(),
                            expected[r][k].to_bits(),
                            "lane {r} step {k}"
                        );
                        assert_eq!(got_p[r][k].to_bits(), expected[r][k].to_bits());
                    }
                    let words = reference[r].words();
                    for (k, wk) in words.iter().enumerate() {
                        assert_eq!(w[k][r], *wk);
                        assert_eq!(wp[k][r], *wk);
                    }
                }
            }
        }
        assert!(misses > 1_000, "{misses} slow paths");
        assert!(tails > 10, "{tails} tail draws");
    }
}
