//! Stage 5 and the assembled chain: sampling, and the [`Simulator`].
//!
//! # Chain (per internal step `m`, then per output sample `n`)
//!
//! ```text
//! geometry → transfer → [+ bias random walk] → [+ white noise, BeforeFilter]
//!          → filter (k·fs) → decimate (every k-th) → [+ white noise, AfterFilter] → ADC
//! ```
//!
//! The stage outputs of every kept sample are exposed in [`Sample`]:
//! - `ideal` — deterministic transfer output at the nominal instant `t_n`
//!   (bias, drift, scale factors, geometry; no jitter, no random walk, no noise);
//! - `filtered` — filter output (includes the random walk, jitter and any
//!   noise injected before the filter);
//! - `noisy` — `filtered` plus the after-filter white noise (= `filtered` when
//!   the noise is placed before the filter);
//! - `output` — the ADC output (= `noisy` without an ADC), with its `clipped` flag.
//!
//! # Sampling and jitter
//!
//! Kept sample `n` is at `t_n = n/fs` (see [`crate::spec`] for the timeline).
//! Clock jitter `σ_t` perturbs the instant at which the sensor input is
//! evaluated at every internal step: `x(t_m + ε_m)`, `ε_m ~ N(0, σ_t²)`
//! independent. With `k = 1` and no filter the output is exactly the signal at
//! the jittered sampling instants (aperture/clock jitter: an error
//! `≈ ε·ẋ`, variance `≈ σ_t² (2π f A)²/2` for a sinusoid of amplitude `A`).
//! With a filter, the jittered samples are what the filter sees, so the jitter
//! error is low-pass filtered with the signal — the model of a sensor whose
//! front end samples with a jittery clock and filters digitally. It does *not*
//! model an analog filter followed by a jittery ADC (where the error `ε·ẏ` would
//! reach the output unfiltered); with `k > 1` every internal step is jittered.
//!
//! # Speed
//!
//! Generation streams with no allocation. Two kernels, both monomorphized
//! per record over the filter order `Ss<N>` and the ADC presence, compute
//! the same chain and give bit-identical output with the same random draws
//! (tested in `crates/magsonde-sim/tests/it/block_kernel.rs`):
//!
//! - the **block kernel**, for constant spin rate, no jitter, no random walk,
//!   no oversampling and no before-filter noise (every report-like record).
//!   Per block of [`BLOCK`] steps: the inputs from a tabulated phasor (an
//!   exact `sin_cos` per block, then `S c_j + C s_j` with the table
//!   `(cos jδ, sin jδ)`: no loop-carried dependency, a few ulps, vectorized),
//!   the filter recursion — fused, for kept samples, with the after-filter
//!   deviates so that the recursion's latency overlaps the generator's work
//!   — then the quantizer over the block ([`Adc::quantize_block`], branch-free
//!   and vectorized), and one `emit`. Warm-up and settling steps run the
//!   input and the filter only: no deviate, no quantizer, no `emit`.
//! - the **general kernel**, sample by sample, for everything else: `sin_cos`
//!   per step when the spin rate changes or with jitter or random walk, `k`
//!   internal filter steps per sample, deviates per step. It fills the same
//!   blocks.
//!
//! So the general features cost nothing when they are off: the choice is made
//! once per record ([`Simulator::uses_block_kernel`]), and
//! [`Simulator::with_general_kernel`] forces the general kernel to measure it
//! (`magsonde bench`, docs/performance.md). [`Simulator::stream_outputs`]
//! skips the clipped flags for a caller that needs the output only.
//!
//! # Random draws
//!
//! In order: the random roll phase (if [`RollPhase::Random`]) once per record;
//! then per internal step the jitter deviate, the random-walk deviate (t > 0),
//! the before-filter noise deviate; per kept sample the after-filter noise
//! deviate. Each is drawn only if the feature is on. Normals use
//! `rand_distr::StandardNormal` (ziggurat).

use std::f64::consts::TAU;

use rand::Rng;
use rand::distr::{Distribution, StandardUniform};
use rand_distr::StandardNormal;
use serde::Serialize;

mod lanes;

pub use lanes::LANES;

use crate::adc::{Adc, floor_fast};
use crate::cpu::{Avx2, CpuPath};
use crate::error::{SimError, SimWarning, finite};
use crate::filter::{
    DiscreteFilter, Discretization, FilterRunner, FrequencyResponse, Pass, SsLanes, Step,
    check_freq,
};
use crate::geometry::cos_sin_deg;
use crate::noise::NoisePlacement;
use crate::normal_lanes;
use crate::rng::RecordRng;
use crate::spec::{RecordSpec, RollPhase, SensorModel};

/// Stage outputs of one kept sample (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Index of the kept sample, from 0.
    pub index: usize,
    /// `t_n = index/fs` (s).
    pub t_s: f64,
    /// Roll angle `θs(t_n)`, reduced to `[0, 2π)` (nominal instant).
    pub roll_rad: f64,
    /// Deterministic transfer output at `t_n`.
    pub ideal: f64,
    /// Filter output.
    pub filtered: f64,
    /// After the after-filter noise.
    pub noisy: f64,
    /// ADC output.
    pub output: f64,
    /// Whether the ADC saturated.
    pub clipped: bool,
}

/// Consecutive kept samples of one record, every stage as a slice of the
/// same length ([`Simulator::stream_blocks`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleBlock<'a> {
    /// Index of the first sample of the block (from 0).
    pub start: usize,
    /// Stage: ideal.
    pub ideal: &'a [f64],
    /// Stage: filtered.
    pub filtered: &'a [f64],
    /// Stage: noisy.
    pub noisy: &'a [f64],
    /// Stage: ADC output.
    pub output: &'a [f64],
    /// Clipped flags.
    pub clipped: &'a [bool],
}

impl SampleBlock<'_> {
    /// Number of samples in the block (1..=[`BLOCK`]).
    pub fn len(&self) -> usize {
        self.output.len()
    }

    /// Always `false`: an emitted block has at least one sample.
    pub fn is_empty(&self) -> bool {
        self.output.is_empty()
    }
}

/// What [`Simulator::stream`] returns besides the samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RecordSummary {
    /// θm (degrees).
    pub angle_deg: f64,
    /// Roll phase φ0 used (rad, fixed or drawn).
    pub roll_phase_rad: f64,
    /// Number of kept samples.
    pub samples: usize,
    /// Number of clipped kept samples.
    pub clipped_count: usize,
}

/// A whole record with every stage collected.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Record {
    /// θm (degrees).
    pub angle_deg: f64,
    /// Roll phase φ0 (rad).
    pub roll_phase_rad: f64,
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Spin rate at t = 0 (Hz).
    pub spin_hz: f64,
    /// Noise-free DC level, [`SensorModel::ideal_dc_level`].
    pub true_dc: f64,
    /// Noise-free spin amplitude, [`SensorModel::ideal_amplitude`].
    pub true_amplitude: f64,
    /// Steady-state DC level after the filter (`true_dc · H(1)`).
    pub filtered_dc: f64,
    /// Steady-state amplitude after the filter (`true_amplitude · |H(e^{j2πf/(k fs)})|`).
    pub filtered_amplitude: f64,
    /// Filter phase at the spin rate (rad).
    pub filter_phase_rad: f64,
    /// Sample times (s).
    pub t_s: Vec<f64>,
    /// Roll angles (rad).
    pub roll_rad: Vec<f64>,
    /// Stage: ideal.
    pub ideal: Vec<f64>,
    /// Stage: filtered.
    pub filtered: Vec<f64>,
    /// Stage: noisy.
    pub noisy: Vec<f64>,
    /// Stage: ADC output.
    pub output: Vec<f64>,
    /// Clipped flags.
    pub clipped: Vec<bool>,
    /// Number of clipped samples.
    pub clipped_count: usize,
}

/// The signal simulator for one sensor and one record spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulator {
    sensor: SensorModel,
    spec: RecordSpec,
    filter: DiscreteFilter,
    warnings: Vec<SimWarning>,
    cos_table: Vec<f64>,
    sin_table: Vec<f64>,
    general_only: bool,
    /// AVX2 for the lock-step kernel, if allowed and available.
    avx2: Option<Avx2>,
}

/// Per-record constants.
#[derive(Debug, Clone, Copy)]
struct Plan {
    a_dc: f64,
    a_s: f64,
    a_c: f64,
    drift: f64,
    phase: PhaseFn,
    dt: f64,
    k: usize,
    n_pre: usize,
    n_keep: usize,
    m_rel_start: i64,
    sigma_before: f64,
    sigma_after: f64,
    jitter: f64,
    rw_step: f64,
    /// The analog filter's output coefficients ([`Discretization::Analog`]).
    analog: Option<AnalogOut>,
}

/// The steady-state output `a_dc + drift·t + a_s sin θs + a_c cos θs` of the analog
/// filter for the plan's input (the filter module's *Analog output*).
#[derive(Debug, Clone, Copy)]
struct AnalogOut {
    a_dc: f64,
    a_s: f64,
    a_c: f64,
}

impl AnalogOut {
    /// The filter `h` (its response at the spin rate and its DC group delay `tau0`)
    /// applied to the input coefficients of `p`.
    fn of(p: &Plan, h: FrequencyResponse, tau0: f64) -> Self {
        let (sin_h, cos_h) = h.phase_rad.sin_cos();
        // a_s sin(θ + φ) + a_c cos(θ + φ) = sin θ (a_s cos φ − a_c sin φ) + cos θ (a_c cos φ + a_s sin φ)
        AnalogOut {
            a_dc: p.a_dc - p.drift * tau0,
            a_s: h.gain * (p.a_s * cos_h - p.a_c * sin_h),
            a_c: h.gain * (p.a_c * cos_h + p.a_s * sin_h),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct PhaseFn {
    phase0_cycles: f64,
    f: f64,
    half_fdot: f64,
}

impl PhaseFn {
    /// θs(t) reduced to [0, 2π).
    #[inline(always)]
    fn roll(&self, t: f64) -> f64 {
        let cyc = self.phase0_cycles + t * (self.f + self.half_fdot * t);
        TAU * (cyc - floor_fast(cyc))
    }
}

#[inline(always)]
fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    StandardNormal.sample(rng)
}

trait Source {
    /// (filter input, ideal) at internal step `m_rel`.
    fn next<R: Rng + ?Sized>(&mut self, m_rel: i64, rng: &mut R) -> (f64, f64);
}

/// Block length of the tabulated phasor and of [`SampleBlock`]s.
pub const BLOCK: usize = 128;

/// Constant spin rate, no jitter, no random walk: tabulated phasor.
///
/// At the start of every block of `BLOCK` internal steps the roll angle θb is
/// evaluated exactly (`sin_cos`); inside the block
/// `sin(θb + jδ) = S c_j + C s_j`, `cos(θb + jδ) = C c_j − S s_j` with the
/// per-simulator table `(c_j, s_j) = (cos jδ, sin jδ)`, `δ = 2πf/(k fs)`. There is
/// no loop-carried dependency and the error stays at a few ulps.
struct PhasorSource<'a> {
    p: Plan,
    cos_t: &'a [f64],
    sin_t: &'a [f64],
    pc: f64,
    qs: f64,
    j: usize,
}

impl<'a> PhasorSource<'a> {
    fn new(p: Plan, cos_t: &'a [f64], sin_t: &'a [f64]) -> Self {
        Self {
            p,
            cos_t,
            sin_t,
            pc: 0.0,
            qs: 0.0,
            j: 0,
        }
    }
}

impl Source for PhasorSource<'_> {
    #[inline(always)]
    fn next<R: Rng + ?Sized>(&mut self, m_rel: i64, _rng: &mut R) -> (f64, f64) {
        let t = m_rel as f64 * self.p.dt;
        if self.j == 0 {
            let (s, c) = self.p.phase.roll(t).sin_cos();
            self.pc = self.p.a_s * s + self.p.a_c * c;
            self.qs = self.p.a_s * c - self.p.a_c * s;
        }
        let j = self.j;
        let v = self.p.a_dc + self.p.drift * t + self.pc * self.cos_t[j] + self.qs * self.sin_t[j];
        self.j = if j + 1 == BLOCK { 0 } else { j + 1 };
        (v, v)
    }
}

/// [`Discretization::Analog`]: the analog filter's output in closed form at the
/// (jittered) instant, with the unfiltered input at the nominal instant as the ideal.
/// The filter that follows is [`Pass`](crate::filter::Pass).
struct AnalogSource {
    p: Plan,
    out: AnalogOut,
}

impl Source for AnalogSource {
    #[inline(always)]
    fn next<R: Rng + ?Sized>(&mut self, m_rel: i64, rng: &mut R) -> (f64, f64) {
        let (p, o) = (&self.p, &self.out);
        let t = m_rel as f64 * p.dt;
        let (s0, c0) = p.phase.roll(t).sin_cos();
        let ideal = p.a_dc + p.drift * t + p.a_s * s0 + p.a_c * c0;
        let (tj, (s, c)) = if p.jitter > 0.0 {
            let tj = t + p.jitter * normal(rng);
            (tj, p.phase.roll(tj).sin_cos())
        } else {
            (t, (s0, c0))
        };
        (o.a_dc + p.drift * tj + o.a_s * s + o.a_c * c, ideal)
    }
}

/// Spin-rate change, jitter or random walk: direct `sin_cos` per step.
struct GeneralSource {
    p: Plan,
    rw: f64,
}

impl Source for GeneralSource {
    #[inline(always)]
    fn next<R: Rng + ?Sized>(&mut self, m_rel: i64, rng: &mut R) -> (f64, f64) {
        let p = &self.p;
        let t = m_rel as f64 * p.dt;
        let base = p.a_dc + p.drift * t;
        let (tr, ideal) = if p.jitter > 0.0 {
            let tj = t + p.jitter * normal(rng);
            let (s, c) = p.phase.roll(tj).sin_cos();
            let (s0, c0) = p.phase.roll(t).sin_cos();
            (p.a_s * s + p.a_c * c, base + p.a_s * s0 + p.a_c * c0)
        } else {
            let (s, c) = p.phase.roll(t).sin_cos();
            let tr = p.a_s * s + p.a_c * c;
            (tr, base + tr)
        };
        if p.rw_step > 0.0 && m_rel > 0 {
            self.rw += p.rw_step * normal(rng);
        }
        (base + tr + self.rw, ideal)
    }
}

trait Quant {
    /// Quantizes a block (see `Adc::quantize_block`); returns the number clipped.
    fn q_block(&self, x: &[f64], out: &mut [f64], clipped: &mut [bool]) -> usize;
    /// Quantizes a block without flags; returns the number clipped.
    fn q_values(&self, x: &[f64], out: &mut [f64]) -> usize;
    /// [`Quant::q_values`], inlined into the caller.
    fn q_values_inline(&self, x: &[f64], out: &mut [f64]) -> usize;
}

struct NoAdc;

impl Quant for NoAdc {
    #[inline(always)]
    fn q_block(&self, x: &[f64], out: &mut [f64], clipped: &mut [bool]) -> usize {
        out.copy_from_slice(x);
        clipped.fill(false);
        0
    }
    #[inline(always)]
    fn q_values(&self, x: &[f64], out: &mut [f64]) -> usize {
        out.copy_from_slice(x);
        0
    }
    #[inline(always)]
    fn q_values_inline(&self, x: &[f64], out: &mut [f64]) -> usize {
        self.q_values(x, out)
    }
}

impl Quant for Adc {
    #[inline(always)]
    fn q_block(&self, x: &[f64], out: &mut [f64], clipped: &mut [bool]) -> usize {
        self.quantize_block(x, out, clipped)
    }
    #[inline(always)]
    fn q_values(&self, x: &[f64], out: &mut [f64]) -> usize {
        self.quantize_values(x, out)
    }
    #[inline(always)]
    fn q_values_inline(&self, x: &[f64], out: &mut [f64]) -> usize {
        self.quantize_values_inline(x, out)
    }
}

/// The stage buffers of one block of kept samples.
struct Stage {
    ideal: [f64; BLOCK],
    filtered: [f64; BLOCK],
    noisy: [f64; BLOCK],
    output: [f64; BLOCK],
    clipped: [bool; BLOCK],
    /// Index of the kept sample in slot 0.
    start: usize,
    /// Whether the clipped flags are wanted (else `clipped` stays empty in
    /// the emitted blocks).
    flags: bool,
}

impl Stage {
    fn new(flags: bool) -> Self {
        Stage {
            flags,
            ideal: [0.0; BLOCK],
            filtered: [0.0; BLOCK],
            noisy: [0.0; BLOCK],
            output: [0.0; BLOCK],
            clipped: [false; BLOCK],
            start: 0,
        }
    }

    /// Quantizes slots `lo..hi` (whose `noisy` is set), emits them as kept
    /// samples `start..start + hi − lo`, and advances `start`.
    #[inline(always)]
    fn flush<Q, E>(&mut self, lo: usize, hi: usize, q: &Q, phase: &PhaseFn, emit: &mut E) -> usize
    where
        Q: Quant,
        E: FnMut(&PhaseFn, &SampleBlock<'_>),
    {
        if lo >= hi {
            return 0;
        }
        let (c, clipped) = if self.flags {
            let c = q.q_block(
                &self.noisy[lo..hi],
                &mut self.output[lo..hi],
                &mut self.clipped[lo..hi],
            );
            (c, &self.clipped[lo..hi])
        } else {
            (
                q.q_values(&self.noisy[lo..hi], &mut self.output[lo..hi]),
                &[][..],
            )
        };
        emit(
            phase,
            &SampleBlock {
                start: self.start,
                ideal: &self.ideal[lo..hi],
                filtered: &self.filtered[lo..hi],
                noisy: &self.noisy[lo..hi],
                output: &self.output[lo..hi],
                clipped,
            },
        );
        self.start += hi - lo;
        c
    }
}

/// The general per-sample kernel: any source, any oversampling factor, noise
/// before or after the filter. Draws in the documented order (per internal
/// step: source deviates, before-filter deviate; per kept sample: the
/// after-filter deviate).
// One function per instantiation (not inlined into the dispatch): each
// kernel gets its own register allocation.
#[inline(never)]
fn run_general<R, S, F, Q, E>(
    p: &Plan,
    mut src: S,
    mut filt: F,
    q: &Q,
    rng: &mut R,
    flags: bool,
    mut emit: E,
) -> usize
where
    R: Rng + ?Sized,
    S: Source,
    F: Step,
    Q: Quant,
    E: FnMut(&PhaseFn, &SampleBlock<'_>),
{
    let mut m_rel = p.m_rel_start;
    let mut step = |m_rel: &mut i64, rng: &mut R| {
        let mut y = 0.0;
        let mut ideal = 0.0;
        for _ in 0..p.k {
            let (u, id) = src.next(*m_rel, rng);
            let u = if p.sigma_before > 0.0 {
                u + p.sigma_before * normal(rng)
            } else {
                u
            };
            y = filt.step(u);
            ideal = id;
            *m_rel += 1;
        }
        (y, ideal)
    };
    for _ in 0..p.n_pre {
        step(&mut m_rel, rng);
    }
    let mut st = Stage::new(flags);
    let mut clipped = 0usize;
    let mut len = 0usize;
    for _ in 0..p.n_keep {
        let (y, ideal) = step(&mut m_rel, rng);
        st.ideal[len] = ideal;
        st.filtered[len] = y;
        st.noisy[len] = if p.sigma_after > 0.0 {
            y + p.sigma_after * normal(rng)
        } else {
            y
        };
        len += 1;
        if len == BLOCK {
            clipped += st.flush(0, len, q, &p.phase, &mut emit);
            len = 0;
        }
    }
    clipped + st.flush(0, len, q, &p.phase, &mut emit)
}

/// The block kernel: constant spin rate, no jitter, no random walk, `k = 1`,
/// no before-filter noise. Per phasor block of `BLOCK` steps: the inputs
/// (no loop-carried dependency), then the filter recursion, then for the
/// kept steps the after-filter deviates (in sample order, as the general
/// kernel draws them), the quantizer and one `emit`. Warm-up steps run the
/// input and the filter only. Bit for bit the general kernel's output.
#[inline(never)]
fn run_phasor<R, F, Q, E>(
    p: &Plan,
    (cos_t, sin_t): (&[f64], &[f64]),
    mut filt: F,
    q: &Q,
    rng: &mut R,
    flags: bool,
    mut emit: E,
) -> usize
where
    R: Rng + ?Sized,
    F: Step,
    Q: Quant,
    E: FnMut(&PhaseFn, &SampleBlock<'_>),
{
    let total = p.n_pre + p.n_keep;
    let (cos_t, sin_t) = (&cos_t[..BLOCK], &sin_t[..BLOCK]);
    let mut st = Stage::new(flags);
    let mut clipped = 0usize;
    let mut n = 0usize;
    while n < total {
        let len = BLOCK.min(total - n);
        let m0 = p.m_rel_start + n as i64;
        let (s, c) = p.phase.roll(m0 as f64 * p.dt).sin_cos();
        let pc = p.a_s * s + p.a_c * c;
        let qs = p.a_s * c - p.a_c * s;
        let u = &mut st.ideal[..len];
        if p.drift == 0.0 {
            // `a_dc + 0·t` is `a_dc` bit for bit: the same values, without
            // the (unvectorizable) integer-to-float conversion of t.
            for (j, uj) in u.iter_mut().enumerate() {
                *uj = p.a_dc + pc * cos_t[j] + qs * sin_t[j];
            }
        } else {
            for (j, uj) in u.iter_mut().enumerate() {
                let t = (m0 + j as i64) as f64 * p.dt;
                *uj = p.a_dc + p.drift * t + pc * cos_t[j] + qs * sin_t[j];
            }
        }
        let lo = p.n_pre.saturating_sub(n).min(len);
        for (y, &u) in st.filtered[..lo].iter_mut().zip(st.ideal[..lo].iter()) {
            *y = filt.step(u);
        }
        if lo < len {
            // One loop for the recursion and the deviates: the filter's
            // latency chain overlaps with the generator's work.
            let (u, f, z) = (
                &st.ideal[lo..len],
                &mut st.filtered[lo..len],
                &mut st.noisy[lo..len],
            );
            if p.sigma_after > 0.0 {
                for ((fj, zj), &uj) in f.iter_mut().zip(z.iter_mut()).zip(u) {
                    let y = filt.step(uj);
                    *fj = y;
                    *zj = y + p.sigma_after * normal(rng);
                }
            } else {
                for ((fj, zj), &uj) in f.iter_mut().zip(z.iter_mut()).zip(u) {
                    let y = filt.step(uj);
                    *fj = y;
                    *zj = y;
                }
            }
            clipped += st.flush(lo, len, q, &p.phase, &mut emit);
        }
        n += len;
    }
    clipped
}

/// What makes [`Discretization::Analog`]'s closed form exact: a constant spin rate, no
/// bias random walk and no noise before the filter.
fn check_analog(sensor: &SensorModel, spec: &RecordSpec) -> Result<(), SimError> {
    let conflict = if spec.spin_rate_change_hz_per_s() != 0.0 {
        Some("a changing spin rate")
    } else if sensor.noise.bias_random_walk() > 0.0 {
        Some("a bias random walk")
    } else if sensor.noise.placement() == NoisePlacement::BeforeFilter
        && sensor.noise.sigma_at_rate(spec.fs_internal_hz()) > 0.0
    {
        Some("noise before the filter")
    } else {
        None
    };
    match conflict {
        None => Ok(()),
        Some(what) => Err(SimError::Incompatible {
            param: "discretization",
            reason: format!(
                "the analog output is exact for a constant spin rate, no random walk and no \
                 noise before the filter, but the configuration has {what}; use the exact \
                 (zero-order-hold) discretization for it"
            ),
        }),
    }
}

impl Simulator {
    /// Validates the combination and designs the filter at `k·fs`.
    pub fn new(sensor: SensorModel, spec: RecordSpec) -> Result<Self, SimError> {
        sensor.bandwidth.validate()?;
        sensor.noise.validate()?;
        let filter = DiscreteFilter::design(
            &sensor.bandwidth,
            sensor.discretization,
            spec.fs_internal_hz(),
        )?;
        if sensor.discretization == Discretization::Analog {
            check_analog(&sensor, &spec)?;
        }
        let mut warnings = spec.warnings();
        warnings.extend_from_slice(filter.warnings());
        let delta = TAU * spec.spin_hz() / spec.fs_internal_hz();
        let (sin_table, cos_table) = (0..BLOCK).map(|j| (j as f64 * delta).sin_cos()).unzip();
        Ok(Self {
            sensor,
            spec,
            filter,
            warnings,
            cos_table,
            sin_table,
            general_only: false,
            avx2: Avx2::detect(CpuPath::Auto),
        })
    }

    /// The same simulator restricted to the general per-sample kernel (see
    /// [`Simulator::uses_block_kernel`]). The output is bit for bit the
    /// same; this exists to measure what the block kernel gains and to test
    /// that the two agree.
    pub fn with_general_kernel(mut self) -> Self {
        self.general_only = true;
        self
    }

    /// The same simulator with the lock-step kernel on instruction set
    /// `path` ([`CpuPath::Auto`] by default: AVX2 where the processor has
    /// it). The output is bit for bit the same on every path
    /// ([`crate::cpu`]).
    pub fn with_cpu_path(mut self, path: CpuPath) -> Self {
        self.avx2 = Avx2::detect(path);
        self
    }

    /// Warnings about the configuration (aliasing, spin reversal, cut-off).
    pub fn warnings(&self) -> &[SimWarning] {
        &self.warnings
    }

    /// The sensor model.
    pub fn sensor(&self) -> &SensorModel {
        &self.sensor
    }

    /// The record spec.
    pub fn spec(&self) -> &RecordSpec {
        &self.spec
    }

    /// The discretized filter.
    pub fn filter(&self) -> &DiscreteFilter {
        &self.filter
    }

    /// Kept samples per record.
    pub fn kept_samples(&self) -> usize {
        self.spec.kept_samples()
    }

    /// Discarded (settling + warm-up) samples per record.
    pub fn discarded_samples(&self) -> usize {
        self.spec.discarded_samples()
    }

    /// Noise-free DC level `b + Sf_axial |M| u_z cos θm` of this spec's field.
    pub fn ideal_dc_level(&self, angle_deg: f64) -> f64 {
        self.sensor
            .ideal_dc_level(self.spec.field_magnitude(), angle_deg)
    }

    /// Noise-free spin amplitude `|Sf_trans| |M| ρ |sin θm|`.
    pub fn ideal_amplitude(&self, angle_deg: f64) -> f64 {
        self.sensor
            .ideal_amplitude(self.spec.field_magnitude(), angle_deg)
    }

    /// Discrete filter response at `freq_hz` (including the k-times
    /// oversampling), i.e. the exact steady-state gain/phase of the record.
    pub fn filter_response(&self, freq_hz: f64) -> Result<FrequencyResponse, SimError> {
        Ok(self.filter.response(check_freq(freq_hz)?))
    }

    /// Analog prototype response `H(j2πf)`.
    pub fn analog_filter_response(&self, freq_hz: f64) -> Result<FrequencyResponse, SimError> {
        Ok(self.filter.analog_response(check_freq(freq_hz)?))
    }

    /// Discrete response at the (initial) spin rate.
    pub fn spin_response(&self) -> FrequencyResponse {
        self.filter.response(self.spec.spin_hz())
    }

    /// Steady-state DC level after the filter, `ideal_dc_level · H(1)`.
    pub fn filtered_dc_level(&self, angle_deg: f64) -> f64 {
        self.ideal_dc_level(angle_deg) * self.filter.dc_gain()
    }

    /// Steady-state spin amplitude after the filter (constant spin rate).
    pub fn filtered_amplitude(&self, angle_deg: f64) -> f64 {
        self.ideal_amplitude(angle_deg) * self.spin_response().gain
    }

    fn plan<R: Rng + ?Sized>(&self, angle_deg: f64, rng: &mut R) -> (Plan, f64) {
        let phi0 = match self.spec.roll_phase() {
            RollPhase::FixedRad(p) => p,
            RollPhase::Random => {
                let u: f64 = StandardUniform.sample(rng);
                u * TAU
            }
        };
        let m = self.spec.field_magnitude();
        let tr = &self.sensor.transfer;
        let u = self.sensor.geometry.sensor_unit_vector();
        let (cm, sm) = cos_sin_deg(angle_deg);
        let k = self.spec.oversampling() as usize;
        let fs = self.spec.fs_hz();
        let fs_int = self.spec.fs_internal_hz();
        let dt = 1.0 / fs_int;
        let n_pre = self.spec.discarded_samples();
        let noise = &self.sensor.noise;
        let (sigma_before, sigma_after) = match noise.placement() {
            NoisePlacement::BeforeFilter => (noise.sigma_at_rate(fs_int), 0.0),
            NoisePlacement::AfterFilter => (0.0, noise.sigma_at_rate(fs)),
        };
        let plan = Plan {
            a_dc: tr.bias() + tr.sf_axial() * m * u[2] * cm,
            a_s: tr.sf_transverse() * m * sm * u[0],
            a_c: tr.sf_transverse() * m * sm * u[1],
            drift: tr.bias_drift_per_s(),
            phase: PhaseFn {
                phase0_cycles: phi0 / TAU,
                f: self.spec.spin_hz(),
                half_fdot: 0.5 * self.spec.spin_rate_change_hz_per_s(),
            },
            dt,
            k,
            n_pre,
            n_keep: self.spec.kept_samples(),
            m_rel_start: -((n_pre * k) as i64) - (k as i64 - 1),
            sigma_before,
            sigma_after,
            jitter: self.spec.jitter_s(),
            rw_step: noise.bias_random_walk() * dt.sqrt(),
            analog: None,
        };
        let plan = Plan {
            analog: (self.sensor.discretization == Discretization::Analog).then(|| {
                let bw = &self.sensor.bandwidth;
                AnalogOut::of(
                    &plan,
                    bw.analog_response(self.spec.spin_hz()),
                    bw.dc_group_delay_s(),
                )
            }),
            ..plan
        };
        (plan, phi0)
    }

    /// Streams one record at angle θm = `angle_deg` (degrees, finite), calling
    /// `emit` for every kept sample. No allocation per sample.
    ///
    /// A thin wrapper over [`Simulator::stream_blocks`] (which is faster when
    /// only some stages are used).
    pub fn stream<R, E>(
        &self,
        angle_deg: f64,
        rng: &mut R,
        mut emit: E,
    ) -> Result<RecordSummary, SimError>
    where
        R: Rng + ?Sized,
        E: FnMut(Sample),
    {
        let dt_out = 1.0 / self.spec.fs_hz();
        self.stream_impl(angle_deg, rng, true, |phase, b| {
            for i in 0..b.len() {
                let index = b.start + i;
                let t_s = index as f64 * dt_out;
                emit(Sample {
                    index,
                    t_s,
                    roll_rad: phase.roll(t_s),
                    ideal: b.ideal[i],
                    filtered: b.filtered[i],
                    noisy: b.noisy[i],
                    output: b.output[i],
                    clipped: b.clipped[i],
                });
            }
        })
    }

    /// Streams one record at angle θm = `angle_deg` (degrees, finite) in
    /// blocks of at most [`BLOCK`] consecutive kept samples, each stage as a
    /// slice. The values and the random draws are exactly those of
    /// [`Simulator::stream`]; no allocation.
    pub fn stream_blocks<R, E>(
        &self,
        angle_deg: f64,
        rng: &mut R,
        mut emit: E,
    ) -> Result<RecordSummary, SimError>
    where
        R: Rng + ?Sized,
        E: FnMut(&SampleBlock<'_>),
    {
        self.stream_impl(angle_deg, rng, true, |_, b| emit(b))
    }

    /// [`Simulator::stream_blocks`] for a caller that needs the ADC output
    /// only (a Monte Carlo reduction): `emit` gets the `output` slice of
    /// each block, and no clipped flags are formed (the summary still
    /// counts them). The values are exactly those of `stream_blocks`.
    pub fn stream_outputs<R, E>(
        &self,
        angle_deg: f64,
        rng: &mut R,
        mut emit: E,
    ) -> Result<RecordSummary, SimError>
    where
        R: Rng + ?Sized,
        E: FnMut(&[f64]),
    {
        self.stream_impl(angle_deg, rng, false, |_, b| emit(b.output))
    }

    /// Streams the records at angles `angles[r]` (degrees, finite) from the
    /// streams `rngs[r]` together (each a [`RecordRng`], whose state words
    /// the lock-step kernel advances in vector registers), calling
    /// `emit(r, block)` for every block of kept samples of record `r`: per
    /// record exactly the blocks, values and random draws of
    /// [`Simulator::stream_blocks`]`(angles[r], &mut rngs[r], …)`, bit for
    /// bit.
    ///
    /// With the block kernel ([`Simulator::uses_block_kernel`]) the
    /// records run in groups of [`LANES`] through the lock-step kernel (the
    /// filter recursions of a group advance together, see the `lanes`
    /// module); a remainder of fewer than [`LANES`] records, and every
    /// record of a configuration that needs the general kernel, runs one
    /// record at a time. Within a block the records are emitted in order;
    /// the blocks of different records interleave, so a caller keeps one
    /// reduction per record. Every angle is checked before anything is
    /// simulated.
    ///
    /// # Panics
    /// If `angles` and `rngs` differ in length (a caller's bug).
    pub fn stream_blocks_group<E>(
        &self,
        angles: &[f64],
        rngs: &mut [RecordRng],
        mut emit: E,
    ) -> Result<(), SimError>
    where
        E: FnMut(usize, &SampleBlock<'_>),
    {
        self.group_impl::<true, _>(angles, rngs, true, |r, _, b| emit(r, b))
    }

    /// [`Simulator::stream_blocks_group`] for a caller that needs the ADC
    /// output only (what [`Simulator::stream_outputs`] is to
    /// [`Simulator::stream_blocks`]): `emit(r, output)`, the values exactly
    /// those of `stream_outputs` per record.
    ///
    /// # Panics
    /// If `angles` and `rngs` differ in length (a caller's bug).
    pub fn stream_outputs_group<E>(
        &self,
        angles: &[f64],
        rngs: &mut [RecordRng],
        mut emit: E,
    ) -> Result<(), SimError>
    where
        E: FnMut(usize, &[f64]),
    {
        self.group_impl::<false, _>(
            angles,
            rngs,
            false,
            #[inline(always)]
            |r, _, b| emit(r, b.output),
        )
    }

    fn group_impl<const FULL: bool, E>(
        &self,
        angles: &[f64],
        rngs: &mut [RecordRng],
        flags: bool,
        mut emit: E,
    ) -> Result<(), SimError>
    where
        E: FnMut(usize, &PhaseFn, &SampleBlock<'_>),
    {
        assert_eq!(angles.len(), rngs.len(), "one stream per record");
        for &a in angles {
            finite("angle_deg", a)?;
        }
        let mut r0 = 0;
        if self.uses_block_kernel() {
            // The remainder runs below, one record at a time.
            let (groups, _) = angles.as_chunks::<LANES>();
            for (ga, gr) in groups.iter().zip(rngs.chunks_exact_mut(LANES)) {
                self.lanes_group::<FULL, _>(
                    ga,
                    gr,
                    flags,
                    #[inline(always)]
                    |r, ph, b| emit(r0 + r, ph, b),
                );
                r0 += LANES;
            }
        }
        for (r, (&a, rng)) in angles.iter().zip(rngs.iter_mut()).enumerate().skip(r0) {
            self.stream_impl(a, rng, flags, |ph, b| emit(r, ph, b))?;
        }
        Ok(())
    }

    /// One lock-step group: the plans (each lane's roll phase from its own
    /// stream, as [`Simulator::stream_blocks`] draws it first), then the
    /// kernel monomorphized over the ADC and the filter order.
    fn lanes_group<const FULL: bool, E>(
        &self,
        angles: &[f64; LANES],
        rngs: &mut [RecordRng],
        flags: bool,
        emit: E,
    ) -> [usize; LANES]
    where
        E: FnMut(usize, &PhaseFn, &SampleBlock<'_>),
    {
        let plans: [Plan; LANES] = std::array::from_fn(|r| self.plan(angles[r], &mut rngs[r]).0);
        // The DC level of each lane's input at the start, as `dispatch_filter`.
        let dcs: [f64; LANES] = std::array::from_fn(|r| {
            let p = &plans[r];
            p.a_dc + p.drift * (p.m_rel_start as f64 * p.dt)
        });
        match &self.sensor.adc {
            Some(adc) => self.lanes_filter::<FULL, _, _>(&plans, &dcs, adc, rngs, flags, emit),
            None => self.lanes_filter::<FULL, _, _>(&plans, &dcs, &NoAdc, rngs, flags, emit),
        }
    }

    fn lanes_filter<const FULL: bool, Q, E>(
        &self,
        p: &[Plan; LANES],
        dcs: &[f64; LANES],
        q: &Q,
        rngs: &mut [RecordRng],
        flags: bool,
        emit: E,
    ) -> [usize; LANES]
    where
        Q: Quant,
        E: FnMut(usize, &PhaseFn, &SampleBlock<'_>),
    {
        let init = self.spec.initial_state();
        let f = &self.filter;
        let t = (&self.cos_table[..], &self.sin_table[..]);
        // The AVX2 copy draws the lanes' deviates together where the
        // ziggurat table could be read back (`normal_lanes`).
        let avx2 = self.avx2.map(|a| (a, normal_lanes::table()));
        macro_rules! go {
            ($filt:expr) => {
                lanes::run_phasor_lanes::<FULL, _, _, _>(p, t, $filt, q, rngs, flags, avx2, emit)
            };
        }
        // The orders of `DiscreteFilter::runner`.
        match f.order() {
            0 => go!(Pass),
            1 => go!(SsLanes::<1, LANES>::new(f, init, dcs)),
            2 => go!(SsLanes::<2, LANES>::new(f, init, dcs)),
            3 => go!(SsLanes::<3, LANES>::new(f, init, dcs)),
            4 => go!(SsLanes::<4, LANES>::new(f, init, dcs)),
            5 => go!(SsLanes::<5, LANES>::new(f, init, dcs)),
            6 => go!(SsLanes::<6, LANES>::new(f, init, dcs)),
            7 => go!(SsLanes::<7, LANES>::new(f, init, dcs)),
            _ => go!(SsLanes::<8, LANES>::new(f, init, dcs)),
        }
    }

    /// Which kernel [`Simulator::stream_blocks`] runs for this configuration:
    /// `true` for the block kernel (constant spin rate, no jitter, no random
    /// walk, no oversampling, no before-filter noise), `false` for the
    /// general per-sample kernel.
    pub fn uses_block_kernel(&self) -> bool {
        !self.general_only
            && !self.is_general()
            && self.spec.oversampling() == 1
            && (self.sensor.noise.placement() == NoisePlacement::AfterFilter
                || self.sensor.noise.sigma_at_rate(self.spec.fs_internal_hz()) == 0.0)
    }

    fn is_general(&self) -> bool {
        self.sensor.discretization == Discretization::Analog
            || self.spec.jitter_s() > 0.0
            || self.sensor.noise.bias_random_walk() > 0.0
            || self.spec.spin_rate_change_hz_per_s() != 0.0
    }

    fn stream_impl<R, E>(
        &self,
        angle_deg: f64,
        rng: &mut R,
        flags: bool,
        emit: E,
    ) -> Result<RecordSummary, SimError>
    where
        R: Rng + ?Sized,
        E: FnMut(&PhaseFn, &SampleBlock<'_>),
    {
        finite("angle_deg", angle_deg)?;
        let (p, phi0) = self.plan(angle_deg, rng);
        let clipped = match &self.sensor.adc {
            Some(adc) => self.dispatch_filter(&p, adc, rng, flags, emit),
            None => self.dispatch_filter(&p, &NoAdc, rng, flags, emit),
        };
        Ok(RecordSummary {
            angle_deg,
            roll_phase_rad: phi0,
            samples: p.n_keep,
            clipped_count: clipped,
        })
    }

    fn dispatch_filter<R, Q, E>(&self, p: &Plan, q: &Q, rng: &mut R, flags: bool, emit: E) -> usize
    where
        R: Rng + ?Sized,
        Q: Quant,
        E: FnMut(&PhaseFn, &SampleBlock<'_>),
    {
        // DC level of the input at the start of the simulation.
        let dc = p.a_dc + p.drift * (p.m_rel_start as f64 * p.dt);
        match self.filter.runner(self.spec.initial_state(), dc) {
            FilterRunner::Pass(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S1(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S2(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S3(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S4(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S5(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S6(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S7(f) => self.kernel(p, f, q, rng, flags, emit),
            FilterRunner::S8(f) => self.kernel(p, f, q, rng, flags, emit),
        }
    }

    #[inline(always)]
    fn kernel<R, F, Q, E>(&self, p: &Plan, f: F, q: &Q, rng: &mut R, flags: bool, emit: E) -> usize
    where
        R: Rng + ?Sized,
        F: Step,
        Q: Quant,
        E: FnMut(&PhaseFn, &SampleBlock<'_>),
    {
        if let Some(out) = p.analog {
            // The filter (`f`) is `Pass`: the design has no states.
            run_general(p, AnalogSource { p: *p, out }, f, q, rng, flags, emit)
        } else if p.jitter > 0.0 || p.rw_step > 0.0 || p.phase.half_fdot != 0.0 {
            run_general(p, GeneralSource { p: *p, rw: 0.0 }, f, q, rng, flags, emit)
        } else if p.k == 1 && p.sigma_before == 0.0 && !self.general_only {
            run_phasor(
                p,
                (&self.cos_table, &self.sin_table),
                f,
                q,
                rng,
                flags,
                emit,
            )
        } else {
            let src = PhasorSource::new(*p, &self.cos_table, &self.sin_table);
            run_general(p, src, f, q, rng, flags, emit)
        }
    }

    /// Simulates one record and collects every stage.
    pub fn simulate_record<R: Rng + ?Sized>(
        &self,
        angle_deg: f64,
        rng: &mut R,
    ) -> Result<Record, SimError> {
        let n = self.kept_samples();
        let mut t_s = Vec::with_capacity(n);
        let mut roll_rad = Vec::with_capacity(n);
        let mut ideal = Vec::with_capacity(n);
        let mut filtered = Vec::with_capacity(n);
        let mut noisy = Vec::with_capacity(n);
        let mut output = Vec::with_capacity(n);
        let mut clipped = Vec::with_capacity(n);
        let summary = self.stream(angle_deg, rng, |s| {
            t_s.push(s.t_s);
            roll_rad.push(s.roll_rad);
            ideal.push(s.ideal);
            filtered.push(s.filtered);
            noisy.push(s.noisy);
            output.push(s.output);
            clipped.push(s.clipped);
        })?;
        let spin = self.spin_response();
        Ok(Record {
            angle_deg,
            roll_phase_rad: summary.roll_phase_rad,
            fs_hz: self.spec.fs_hz(),
            spin_hz: self.spec.spin_hz(),
            true_dc: self.ideal_dc_level(angle_deg),
            true_amplitude: self.ideal_amplitude(angle_deg),
            filtered_dc: self.filtered_dc_level(angle_deg),
            filtered_amplitude: self.ideal_amplitude(angle_deg) * spin.gain,
            filter_phase_rad: spin.phase_rad,
            t_s,
            roll_rad,
            ideal,
            filtered,
            noisy,
            output,
            clipped,
            clipped_count: summary.clipped_count,
        })
    }
}
