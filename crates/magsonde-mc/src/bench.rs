//! The reference baseline of the "report-mc" workload (issue 8): a tight,
//! hand-written loop that does the per-sample work of one trial and nothing
//! else, to measure the general engine against.
//!
//! The workload (`scenarios/bench/report-mc.toml`): |M| = 0.46, θ₂ = 75°,
//! Sf = 82 bits per field unit, b = 88.77 bits; twelve records (the angles of
//! ARL-MR-524 Table 2), each with a uniformly random roll phase φ₀,
//! `W = 500` warm-up samples (simulated, discarded) and `N = 1000` kept
//! samples at fs = 1000 Hz, f_spin = 10 Hz. Per sample `m` (from `−W`):
//!
//! ```text
//! x[m] = b + Sf|M| cos θ₂ cos θm + Sf|M| sin θ₂ sin θm · sin(φ₀ + 2π f m/fs)   (Eq 4)
//! y[m] = a·y[m−1] + (1 − a)·x[m],   a = exp(−2π fc/fs),   y[−W−1] = x's DC level
//! kept (m ≥ 0):  q[m] = clamp(round(y[m] + σ z[m]), 0, 255),   z ~ N(0, 1)
//! ```
//!
//! with the sinusoid from a tabulated phasor (one `sin_cos` per 128 samples,
//! then `S cos jδ + C sin jδ` from a table: no loop-carried dependency but
//! the filter's; a phasor recurrence with a complex multiplication per
//! sample measured 20–30 % slower, its chain adding to the filter's), the normal deviates from `rand_distr`'s
//! ziggurat on the record's Xoshiro256++ stream (drawn for kept samples
//! only), and a running sum, minimum and maximum. Per trial: the OLS slope of
//! the mean against cos θm over (|M| cos θ₂) is Sf_avg, of (max − min)/2
//! against |sin θm| over (|M| sin θ₂) is Sf_p2p, and their ratio.
//!
//! This is *not* the engine: no configuration, no general features, no
//! intervals or diagnostics. `magsonde bench` times it next to the engine on
//! the same machine and in the same process (docs/performance.md), and the
//! test `crates/magsonde-mc/tests/it/bench_reference.rs` checks that its ratio agrees
//! statistically with the engine's. Its random streams use the same
//! [`RecordKey`] seeding as the engine, but the draws are not the same
//! sequence (the phasor and the rounding differ in the last bits), so the
//! agreement is statistical, not bit for bit.
//!
//! # References
//! - A. A. Thompson, *A Procedure for Calibrating Magnetic Sensors*, ARL-MR-524,
//!   2002 (Eq 4, §3 reductions).
//! - G. Marsaglia, W. W. Tsang, "The ziggurat method for generating random
//!   variables", *J. Stat. Softw.* 5(8), 2000 (`rand_distr::StandardNormal`).

pub mod measure;
pub mod results;

use std::f64::consts::TAU;

use magsonde_sim::rng::RecordKey;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// The report-mc parameters the loop hard-codes (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceWorkload {
    /// |M| (field units).
    pub field: f64,
    /// θ₂ (degrees).
    pub mount_deg: f64,
    /// Sf (bits per field unit), axial = transverse.
    pub scale_factor: f64,
    /// b (bits).
    pub bias: f64,
    /// θm of each record (degrees).
    pub angles_deg: Vec<f64>,
    /// f_spin (Hz).
    pub spin_hz: f64,
    /// fs (Hz).
    pub fs_hz: f64,
    /// First-order cut-off fc (Hz).
    pub cutoff_hz: f64,
    /// Warm-up samples W.
    pub warmup: usize,
    /// Kept samples N.
    pub kept: usize,
    /// σ of the after-filter noise (bits).
    pub sigma: f64,
    /// Lowest and highest ADC code.
    pub codes: (f64, f64),
    /// `(cos jδ, sin jδ)`, `j < TABLE`, for `δ = 2π f_spin/fs` = `.2` (a
    /// record rebuilds them when `spin_hz` or `fs_hz` was changed since).
    tables: Box<([f64; TABLE], [f64; TABLE], f64)>,
}

/// Length of the phasor's rotation table (samples per exact `sin_cos`).
const TABLE: usize = 128;

/// Records advanced together by [`ReferenceWorkload::trial_lockstep`]: the
/// twelve records of report-mc in one group.
pub const LOCKSTEP_LANES: usize = 12;

/// `1.5·2^52`: for `|x| ≤ 2^51`, `(x + MAGIC) − MAGIC` is `x` rounded to
/// the nearest integer, ties to even.
const MAGIC: f64 = 6_755_399_441_055_744.0;

/// Nearest integer, ties away from zero, of a clamped code `x ≥ −½`
/// (`floor(x + ½)`; −½ gives −0): ties to even by the `MAGIC` addition, then
/// a tie that went down goes up. Two adds, a compare and a select, which
/// the compiler vectorizes on any x86-64 (a float-to-integer conversion
/// or `floor` is not vectorized without SSE4.1).
#[inline(always)]
fn round_code(x: f64) -> f64 {
    let r = (x + MAGIC) - MAGIC;
    if x - r == 0.5 { r + 1.0 } else { r }
}

/// `ys[j][r] += σ·z_j` for every step `j`, the deviates `z_j` drawn from
/// `rng` in order: the deviates of one record of the lock-step loop.
///
/// A function of its own, never inlined, that calls
/// `Distribution::sample` directly: through `Rng::sample` the compiler
/// inlined the sampler in some builds and not in others, and the same loop
/// ran at 3.1 or 3.9 ns per sample from one build to the next
/// (docs/performance.md, third pass). The serial loop calls it the same
/// way. A local copy of the stream keeps its state in registers for the
/// whole block.
#[inline(never)]
fn add_noise_lane<const L: usize, R: Rng + Clone>(
    rng: &mut R,
    ys: &mut [[f64; L]],
    r: usize,
    sigma: f64,
) {
    let mut g = rng.clone();
    for yj in ys {
        let z: f64 = Distribution::sample(&StandardNormal, &mut g);
        yj[r] += sigma * z;
    }
    *rng = g;
}

/// One trial of the reference loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceTrial {
    /// Sf from the average line.
    pub sf_average: f64,
    /// Sf from the (max − min)/2 line.
    pub sf_amplitude: f64,
    /// `sf_amplitude / sf_average`.
    pub ratio: f64,
}

impl ReferenceWorkload {
    /// The report-mc workload of issue 8 (`scenarios/bench/report-mc.toml`).
    pub fn report_mc() -> Self {
        ReferenceWorkload {
            field: 0.46,
            mount_deg: 75.0,
            scale_factor: 82.0,
            bias: 88.77,
            angles_deg: vec![
                180.0, 0.0, 180.0, 0.0, 343.7, 17.4, 238.8, 256.6, 190.1, 196.8, 214.1, 14.6,
            ],
            spin_hz: 10.0,
            fs_hz: 1000.0,
            cutoff_hz: 16.0,
            warmup: 500,
            kept: 1000,
            sigma: 0.5,
            codes: (0.0, 255.0),
            tables: Box::new(([0.0; TABLE], [0.0; TABLE], f64::NAN)),
        }
        .with_tables()
    }

    fn with_tables(mut self) -> Self {
        self.tables = Box::new(Self::tables_for(TAU * self.spin_hz / self.fs_hz));
        self
    }

    fn tables_for(d: f64) -> ([f64; TABLE], [f64; TABLE], f64) {
        let mut t = ([0.0; TABLE], [0.0; TABLE], d);
        for j in 0..TABLE {
            let (s, c) = (j as f64 * d).sin_cos();
            t.0[j] = c;
            t.1[j] = s;
        }
        t
    }

    /// Samples simulated per trial (warm-up included).
    pub fn samples_per_trial(&self) -> usize {
        self.angles_deg.len() * (self.warmup + self.kept)
    }

    /// One record: returns (mean, (max − min)/2) of the kept samples.
    ///
    /// Never inlined, so that every binary that times it (`magsonde bench`,
    /// the criterion bench) runs the same machine code, as the engine's
    /// kernels are.
    #[inline(never)]
    pub fn record<R: Rng>(&self, angle_deg: f64, rng: &mut R) -> (f64, f64) {
        let phi0 = rng.random::<f64>() * TAU;
        let (st2, ct2) = self.mount_deg.to_radians().sin_cos();
        let (sm, cm) = angle_deg.to_radians().sin_cos();
        let k = self.scale_factor * self.field;
        let dc = self.bias + k * ct2 * cm;
        let amp = k * st2 * sm;
        let a = (-TAU * self.cutoff_hz / self.fs_hz).exp();
        let one_a = 1.0 - a;
        let w_rad = TAU * self.spin_hz / self.fs_hz;
        let rebuilt;
        let tables = if self.tables.2 == w_rad {
            &*self.tables
        } else {
            rebuilt = Self::tables_for(w_rad);
            &rebuilt
        };
        let (lo_code, hi_code) = self.codes;
        let (mut sum, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        let mut y = dc;
        let total = self.warmup + self.kept;
        let mut n = 0;
        while n < total {
            // Phasor: one sin_cos per block, then the rotation table.
            let (s0, c0) = (phi0 + w_rad * (n as f64 - self.warmup as f64)).sin_cos();
            let (ps, pc) = (amp * s0, amp * c0);
            let len = TABLE.min(total - n);
            let (cos_t, sin_t) = (&tables.0[..len], &tables.1[..len]);
            // Warm-up steps of the block: the recursion only.
            let j0 = self.warmup.saturating_sub(n).min(len);
            for (&c, &s) in cos_t[..j0].iter().zip(&sin_t[..j0]) {
                y = a * y + one_a * (dc + ps * c + pc * s);
            }
            for (&c, &s) in cos_t[j0..].iter().zip(&sin_t[j0..]) {
                y = a * y + one_a * (dc + ps * c + pc * s);
                // The sampler called directly, as in `add_noise_lane`.
                let z: f64 = Distribution::sample(&StandardNormal, rng);
                let v = y + self.sigma * z;
                let q = round_code(v.clamp(lo_code - 0.5, hi_code + 0.25));
                sum += q;
                lo = if q < lo { q } else { lo };
                hi = if q > hi { q } else { hi };
            }
            n += len;
        }
        (sum / self.kept as f64, 0.5 * (hi - lo))
    }

    /// The records of [`ReferenceWorkload::trial_lockstep`] advanced
    /// together: `L` records in structure-of-arrays form (one array per
    /// quantity, one slot per record), so the `L` first-order recursions of
    /// a step are `L` independent multiply-adds the compiler vectorizes and
    /// no sample waits on the previous sample of its own record but one
    /// step of latency shared by all `L`. The sinusoid comes from the
    /// rotation table as in [`ReferenceWorkload::record`]; each record
    /// draws its roll phase and then its deviates, in sample order, from its
    /// own stream `rngs[r]`. Returns per record (mean, (max − min)/2).
    ///
    /// Never inlined, for the reason given at [`ReferenceWorkload::record`].
    #[inline(never)]
    pub fn records_lockstep<const L: usize, R: Rng + Clone>(
        &self,
        angles_deg: &[f64; L],
        rngs: &mut [R; L],
    ) -> [(f64, f64); L] {
        let (st2, ct2) = self.mount_deg.to_radians().sin_cos();
        let k = self.scale_factor * self.field;
        let mut phi0 = [0.0; L];
        let mut dc = [0.0; L];
        let mut amp = [0.0; L];
        for r in 0..L {
            phi0[r] = rngs[r].random::<f64>() * TAU;
            let (sm, cm) = angles_deg[r].to_radians().sin_cos();
            dc[r] = self.bias + k * ct2 * cm;
            amp[r] = k * st2 * sm;
        }
        let a = (-TAU * self.cutoff_hz / self.fs_hz).exp();
        let one_a = 1.0 - a;
        let w_rad = TAU * self.spin_hz / self.fs_hz;
        let rebuilt;
        let tables = if self.tables.2 == w_rad {
            &*self.tables
        } else {
            rebuilt = Self::tables_for(w_rad);
            &rebuilt
        };
        let (lo_code, hi_code) = (self.codes.0 - 0.5, self.codes.1 + 0.25);
        let mut sum = [0.0; L];
        let mut lo = [f64::INFINITY; L];
        let mut hi = [f64::NEG_INFINITY; L];
        let mut y = dc;
        let mut yb = [[0.0; L]; TABLE];
        let total = self.warmup + self.kept;
        let mut n = 0;
        while n < total {
            let mut ps = [0.0; L];
            let mut pc = [0.0; L];
            for r in 0..L {
                let (s0, c0) = (phi0[r] + w_rad * (n as f64 - self.warmup as f64)).sin_cos();
                ps[r] = amp[r] * s0;
                pc[r] = amp[r] * c0;
            }
            let len = TABLE.min(total - n);
            let (cos_t, sin_t) = (&tables.0[..len], &tables.1[..len]);
            let j0 = self.warmup.saturating_sub(n).min(len);
            for (&c, &s) in cos_t[..j0].iter().zip(&sin_t[..j0]) {
                for r in 0..L {
                    y[r] = a * y[r] + one_a * (dc[r] + ps[r] * c + pc[r] * s);
                }
            }
            if j0 < len {
                // The kept steps in three passes over the block: the
                // recursions across the records; the deviates record by
                // record (each stream's state stays in registers for the
                // whole block); rounding and the running sums, minima and
                // maxima across the records again.
                let kept = len - j0;
                for (yj, (&c, &s)) in yb[..kept]
                    .iter_mut()
                    .zip(cos_t[j0..].iter().zip(&sin_t[j0..]))
                {
                    for r in 0..L {
                        y[r] = a * y[r] + one_a * (dc[r] + ps[r] * c + pc[r] * s);
                    }
                    *yj = y;
                }
                for (r, rng) in rngs.iter_mut().enumerate() {
                    add_noise_lane(rng, &mut yb[..kept], r, self.sigma);
                }
                for yj in &yb[..kept] {
                    for r in 0..L {
                        let q = round_code(yj[r].clamp(lo_code, hi_code));
                        sum[r] += q;
                        lo[r] = if q < lo[r] { q } else { lo[r] };
                        hi[r] = if q > hi[r] { q } else { hi[r] };
                    }
                }
            }
            n += len;
        }
        let mut out = [(0.0, 0.0); L];
        for r in 0..L {
            out[r] = (sum[r] / self.kept as f64, 0.5 * (hi[r] - lo[r]));
        }
        out
    }

    /// Trial `trial` with the records in lock-step
    /// ([`ReferenceWorkload::records_lockstep`], groups of
    /// [`LOCKSTEP_LANES`] records; a remainder runs one record at a time)
    /// and the same seeding, model and reduction as
    /// [`ReferenceWorkload::trial`]: the same numbers up to the last bits of
    /// the phasor, not bit for bit (the phase of a block is computed the
    /// same way, so in practice they agree exactly; the test
    /// `crates/magsonde-mc/tests/it/bench_reference.rs` compares them).
    ///
    /// This is the yardstick the engine is measured against (issue 15):
    /// the serial [`ReferenceWorkload::trial`] spends most of a warm-up
    /// sample waiting on the filter recursion of the previous one.
    pub fn trial_lockstep(&self, seed: u64, trial: u64) -> ReferenceTrial {
        let n = self.angles_deg.len();
        let mut reduced = Vec::with_capacity(n);
        let (groups, rest) = self.angles_deg.as_chunks::<LOCKSTEP_LANES>();
        let mut r0 = 0u64;
        for angles in groups {
            let mut rngs: [_; LOCKSTEP_LANES] =
                std::array::from_fn(|i| RecordKey::new(seed, 0, trial, r0 + i as u64).rng());
            reduced.extend_from_slice(&self.records_lockstep(angles, &mut rngs));
            r0 += LOCKSTEP_LANES as u64;
        }
        for &angle in rest {
            let mut rng = RecordKey::new(seed, 0, trial, r0).rng();
            reduced.push(self.record(angle, &mut rng));
            r0 += 1;
        }
        self.fit(&reduced)
    }

    /// Trial `trial` with the engine's record seeding
    /// (`RecordKey { seed, 0, trial, r }`), one record at a time.
    pub fn trial(&self, seed: u64, trial: u64) -> ReferenceTrial {
        let reduced: Vec<(f64, f64)> = self
            .angles_deg
            .iter()
            .enumerate()
            .map(|(r, &angle)| {
                let mut rng = RecordKey::new(seed, 0, trial, r as u64).rng();
                self.record(angle, &mut rng)
            })
            .collect();
        self.fit(&reduced)
    }

    /// The two OLS slopes of a trial from its records' (mean, (max − min)/2).
    fn fit(&self, reduced: &[(f64, f64)]) -> ReferenceTrial {
        let n = self.angles_deg.len();
        let (mut sx1, mut sy1, mut sxx1, mut sxy1) = (0.0, 0.0, 0.0, 0.0);
        let (mut sx2, mut sy2, mut sxx2, mut sxy2) = (0.0, 0.0, 0.0, 0.0);
        for (&angle, &(mean, half_p2p)) in self.angles_deg.iter().zip(reduced) {
            let rad = angle.to_radians();
            let (x1, x2) = (rad.cos(), rad.sin().abs());
            sx1 += x1;
            sy1 += mean;
            sxx1 += x1 * x1;
            sxy1 += x1 * mean;
            sx2 += x2;
            sy2 += half_p2p;
            sxx2 += x2 * x2;
            sxy2 += x2 * half_p2p;
        }
        let nf = n as f64;
        let slope =
            |sx: f64, sy: f64, sxx: f64, sxy: f64| (sxy - sx * sy / nf) / (sxx - sx * sx / nf);
        let th2 = self.mount_deg.to_radians();
        let sf_average = slope(sx1, sy1, sxx1, sxy1) / (self.field * th2.cos());
        let sf_amplitude = slope(sx2, sy2, sxx2, sxy2) / (self.field * th2.sin());
        ReferenceTrial {
            sf_average,
            sf_amplitude,
            ratio: sf_amplitude / sf_average,
        }
    }
}
