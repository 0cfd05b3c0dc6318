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
//! test `tests/bench_reference.rs` checks that its ratio agrees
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

use std::f64::consts::TAU;

use magsonde_sim::rng::RecordKey;
use rand::Rng;
use rand_distr::StandardNormal;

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
                let z: f64 = rng.sample(StandardNormal);
                let v = y + self.sigma * z;
                // Nearest, ties away from zero, for the clamped
                // (non-negative) range: floor(v + ½) by truncation.
                let q = ((v.clamp(lo_code - 0.5, hi_code + 0.25) + 0.5) as i64) as f64;
                sum += q;
                lo = if q < lo { q } else { lo };
                hi = if q > hi { q } else { hi };
            }
            n += len;
        }
        (sum / self.kept as f64, 0.5 * (hi - lo))
    }

    /// Trial `trial` with the engine's record seeding
    /// (`RecordKey { seed, 0, trial, r }`).
    pub fn trial(&self, seed: u64, trial: u64) -> ReferenceTrial {
        let n = self.angles_deg.len();
        let (mut sx1, mut sy1, mut sxx1, mut sxy1) = (0.0, 0.0, 0.0, 0.0);
        let (mut sx2, mut sy2, mut sxx2, mut sxy2) = (0.0, 0.0, 0.0, 0.0);
        for (r, &angle) in self.angles_deg.iter().enumerate() {
            let mut rng = RecordKey::new(seed, 0, trial, r as u64).rng();
            let (mean, half_p2p) = self.record(angle, &mut rng);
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
