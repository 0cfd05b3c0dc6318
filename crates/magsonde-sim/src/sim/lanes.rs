//! The multi-record (lock-step) block kernel: `L` records of one simulator
//! — the same length, filter, noise and ADC, any angles and roll phases —
//! advanced together.
//!
//! # Why
//!
//! A first-order recursion `y = a·y + (1 − a)·u` is a loop-carried chain of
//! a multiply and an add: one record alone spends most of a warm-up step
//! waiting for the previous step. `L` records of one trial are independent,
//! so their recursions can advance in lock-step: per step one vector
//! operation over the lanes, `L` chains whose latencies overlap.
//!
//! # Bit identity
//!
//! Per lane the kernel does exactly the arithmetic of the single-record
//! block kernel (`run_phasor`), in the same order: the phasor of a block
//! from the lane's own roll phase, the inputs `a_dc + pc·c_j + qs·s_j`, the
//! filter step of [`crate::filter::SsLanes`] (the single runner's
//! operations lane by lane), `y + σ·z` with `z` from the lane's own stream
//! in sample order, and the same quantizer over the same block of kept
//! samples. Only the order *across* lanes changes, and the lanes share
//! nothing, so every record, stage and random draw is bit for bit what
//! [`Simulator::stream_blocks`] gives (`crates/magsonde-sim/tests/it/lockstep_kernel.rs`). Rust
//! never contracts a multiply and an add into an FMA on its own, so the
//! results do not depend on the vector width the compiler picks either.
//!
//! # Layout
//!
//! Per block of [`BLOCK`] steps: the inputs and the filter outputs in
//! step-major arrays (`[step][lane]`, what the recursion reads and writes
//! as vectors), then the deviates of the kept steps into lane-major
//! `noisy`, then the quantizer per lane and one `emit` per lane. The
//! `FULL` variant also transposes `ideal` and `filtered` into lane-major
//! slices for [`SampleBlock`]; the outputs-only variant (the Monte Carlo
//! engine) leaves them empty.
//!
//! The deviates: in the AVX2 copy the four lanes' streams advance together
//! in vector registers ([`crate::normal_lanes`]); in the portable copy (or
//! if the ziggurat table could not be read back) lane by lane, the lane's
//! generator state in registers for the whole block. Either way each lane
//! draws `StandardNormal`'s deviates from its own stream in sample order.

use super::{BLOCK, PhaseFn, Plan, Quant, SampleBlock, normal};
use crate::cpu::Avx2;
use crate::filter::LaneStep;
use crate::normal_lanes::{ZigTable, lane_rng, lane_words};
use crate::rng::RecordRng;

/// Records advanced together by one lock-step kernel call. Four lanes are
/// two SSE2 vectors or one AVX2 vector of `f64`; more lanes would not fit
/// the stage buffers in L1 (measured, docs/performance.md).
pub const LANES: usize = 4;

/// The lanes of the kernel (one name for the arrays' length).
const L: usize = LANES;

/// The stage buffers of the lanes for one block.
struct LaneStage {
    /// Inputs, step-major.
    u: [[f64; L]; BLOCK],
    /// Filter outputs, step-major.
    y: [[f64; L]; BLOCK],
    /// Lane-major copies for `FULL` emits.
    ideal: [[f64; BLOCK]; L],
    filtered: [[f64; BLOCK]; L],
    noisy: [[f64; BLOCK]; L],
    output: [[f64; BLOCK]; L],
    clipped: [[bool; BLOCK]; L],
}

/// The lock-step block kernel over the lanes with plans `p` (the same
/// timeline, drift, noise; per-lane amplitudes and phases), filter lanes
/// `filt` and the lanes' streams `rngs` (length [`LANES`], each already
/// past its roll-phase draw). Calls `emit(lane, phase, block)` for every
/// block of kept samples of every lane, lane by lane within a block.
/// Returns the clipped count per lane.
///
/// With `avx2` the kernel runs in its copy compiled for AVX2, the
/// quantizer inlined and, given the ziggurat table, the lanes' deviates
/// drawn together ([`crate::cpu`], [`crate::normal_lanes`]); the output
/// is the same bits.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(super) fn run_phasor_lanes<const FULL: bool, F, Q, E>(
    p: &[Plan; L],
    tables: (&[f64], &[f64]),
    filt: F,
    q: &Q,
    rngs: &mut [RecordRng],
    flags: bool,
    avx2: Option<(Avx2, Option<&ZigTable>)>,
    emit: E,
) -> [usize; L]
where
    F: LaneStep<L>,
    Q: Quant,
    E: FnMut(usize, &PhaseFn, &SampleBlock<'_>),
{
    match avx2 {
        Some((a, zig)) => a.run(
            #[inline(always)]
            || {
                let noise = zig.map(|t| (a, t));
                lanes_body::<FULL, true, F, Q, E>(p, tables, filt, q, rngs, flags, noise, emit)
            },
        ),
        None => lanes_body::<FULL, false, F, Q, E>(p, tables, filt, q, rngs, flags, None, emit),
    }
}

/// The kernel; `INLINE_Q` inlines the quantizer (the AVX2 copy); with
/// `lane_noise` the lanes' deviates are drawn together.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lanes_body<const FULL: bool, const INLINE_Q: bool, F, Q, E>(
    p: &[Plan; L],
    (cos_t, sin_t): (&[f64], &[f64]),
    mut filt: F,
    q: &Q,
    rngs: &mut [RecordRng],
    flags: bool,
    lane_noise: Option<(Avx2, &ZigTable)>,
    mut emit: E,
) -> [usize; L]
where
    F: LaneStep<L>,
    Q: Quant,
    E: FnMut(usize, &PhaseFn, &SampleBlock<'_>),
{
    debug_assert_eq!(rngs.len(), L);
    let p0 = &p[0];
    let total = p0.n_pre + p0.n_keep;
    let (cos_t, sin_t) = (&cos_t[..BLOCK], &sin_t[..BLOCK]);
    let mut st: Box<LaneStage> = Box::new(LaneStage {
        u: [[0.0; L]; BLOCK],
        y: [[0.0; L]; BLOCK],
        ideal: [[0.0; BLOCK]; L],
        filtered: [[0.0; BLOCK]; L],
        noisy: [[0.0; BLOCK]; L],
        output: [[0.0; BLOCK]; L],
        clipped: [[false; BLOCK]; L],
    });
    let a_dc: [f64; L] = std::array::from_fn(|r| p[r].a_dc);
    let mut clipped = [0usize; L];
    let mut start = 0usize;
    let mut n = 0usize;
    while n < total {
        let len = BLOCK.min(total - n);
        let m0 = p0.m_rel_start + n as i64;
        let mut pc = [0.0; L];
        let mut qs = [0.0; L];
        for r in 0..L {
            let (s, c) = p[r].phase.roll(m0 as f64 * p0.dt).sin_cos();
            pc[r] = p[r].a_s * s + p[r].a_c * c;
            qs[r] = p[r].a_s * c - p[r].a_c * s;
        }
        let st = &mut *st;
        if p0.drift == 0.0 {
            for (j, uj) in st.u[..len].iter_mut().enumerate() {
                for r in 0..L {
                    uj[r] = a_dc[r] + pc[r] * cos_t[j] + qs[r] * sin_t[j];
                }
            }
        } else {
            for (j, uj) in st.u[..len].iter_mut().enumerate() {
                let t = (m0 + j as i64) as f64 * p0.dt;
                for r in 0..L {
                    uj[r] = a_dc[r] + p0.drift * t + pc[r] * cos_t[j] + qs[r] * sin_t[j];
                }
            }
        }
        for (yj, uj) in st.y[..len].iter_mut().zip(&st.u[..len]) {
            *yj = filt.step_lanes(uj);
        }
        let lo = p0.n_pre.saturating_sub(n).min(len);
        if lo < len {
            let kept = len - lo;
            match lane_noise {
                Some((a, t)) if p0.sigma_after > 0.0 => {
                    let mut w = lane_words(rngs);
                    a.noisy_lanes(&mut w, t, &st.y[lo..len], p0.sigma_after, &mut st.noisy);
                    for (r, rng) in rngs.iter_mut().enumerate() {
                        *rng = lane_rng(&w, r);
                    }
                }
                _ => {
                    for (r, rng) in rngs.iter_mut().enumerate() {
                        let z = &mut st.noisy[r][..kept];
                        if p0.sigma_after > 0.0 {
                            // A local copy of the stream for the block: its
                            // state stays in registers (through `&mut` it is
                            // stored back after every draw), then is written
                            // back once.
                            let mut g = rng.clone();
                            for (zj, yj) in z.iter_mut().zip(&st.y[lo..len]) {
                                *zj = yj[r] + p0.sigma_after * normal(&mut g);
                            }
                            *rng = g;
                        } else {
                            for (zj, yj) in z.iter_mut().zip(&st.y[lo..len]) {
                                *zj = yj[r];
                            }
                        }
                    }
                }
            }
            for r in 0..L {
                if FULL {
                    for (k, (uj, yj)) in st.u[lo..len].iter().zip(&st.y[lo..len]).enumerate() {
                        st.ideal[r][k] = uj[r];
                        st.filtered[r][k] = yj[r];
                    }
                }
                let (c, cl) = if flags {
                    let c = q.q_block(
                        &st.noisy[r][..kept],
                        &mut st.output[r][..kept],
                        &mut st.clipped[r][..kept],
                    );
                    (c, &st.clipped[r][..kept])
                } else {
                    let (x, out) = (&st.noisy[r][..kept], &mut st.output[r][..kept]);
                    let c = if INLINE_Q {
                        q.q_values_inline(x, out)
                    } else {
                        q.q_values(x, out)
                    };
                    (c, &[][..])
                };
                clipped[r] += c;
                let (ideal, filtered, noisy): (&[f64], &[f64], &[f64]) = if FULL {
                    (
                        &st.ideal[r][..kept],
                        &st.filtered[r][..kept],
                        &st.noisy[r][..kept],
                    )
                } else {
                    (&[], &[], &[])
                };
                emit(
                    r,
                    &p[r].phase,
                    &SampleBlock {
                        start,
                        ideal,
                        filtered,
                        noisy,
                        output: &st.output[r][..kept],
                        clipped: cl,
                    },
                );
            }
            start += kept;
        }
        n += len;
    }
    clipped
}
